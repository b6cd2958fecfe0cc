"""Fuzz the command line: every subcommand, every option, valid and invalid values mixed.

Each case is a command with some of its options, drawn from a table that knows, for every option
of every command, values that are valid (small: a valid run takes a second at most) and values
that are not (NaN, inf, huge and tiny numbers, negatives, empty, "--", non-numbers, wrong counts,
unknown names, folders, FIFOs and devices where a file goes, ...), plus unknown, duplicated,
dangling and missing options. The table is checked against ``build_parser()``: an option added
to a command without an entry here fails test_every_option_is_fuzzed.

Every case runs ``main(argv)`` in-process and must give: no exception out of main and no
traceback; exit 2 with exactly one short line on stderr ("pvtol <command>: error: ..."), naming
options as typed (never a library name such as t_final), and nothing on stdout, whenever any
input is invalid; exit 0 on valid input. A few cases run in a real subprocess as well.

Default run: FUZZ_DEFAULT cases per command. ``pytest -m fuzz``: FUZZ_CASES in all, counted.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass, field

import pytest
from fuzzing import FUZZ_CASES, CaseTimeout, Tally, time_limit
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from pvtol.cli.main import COMMANDS, build_parser, main

#: cases per command in the default run
FUZZ_DEFAULT = 20
HALF_PI = math.pi / 2

# ---------------------------------------------------------------- value pools

NUM_BAD = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "abc",
    "",
    "--",
    "1,2",
    "1e999",
    "0x10",
    " ",
    "1..2",
    "1e",
    "+-1",
    "∞",
    "9" * 5000,
]
POS_BAD = NUM_BAD + ["0", "-1", "-1e-300", "-0", "-5e-324"]
NONNEG_BAD = NUM_BAD + ["-1", "-1e-300"]
INT_BAD = ["1.5", "1e3", "abc", "", "--", "nan", "0x10", "1 2", "9" * 5000, "inf"]
POSINT_BAD = INT_BAD + ["0", "-1"]
NONNEGINT_BAD = INT_BAD + ["-1"]
SIX_BAD = [
    "1,2,3",
    "1,2,3,4,5,6,7",
    "1,,2,3,4,5",
    "nan,0,0,0,0,0",
    "0,0,0,inf,0,0",
    "a,0,0,0,0,0",
    "",
    "--",
    "0;0;0;0;0;0",
    "0,0,0,0,0,0,",
    ",".join(["1"] * 1000),
    "0,0,1e999,0,0,0",
]
BOUNDS_BAD = ["nan,0", "1", "1,2,3", "a,0", "", "--", "0,", ",0", "1e999,0"]
NAME_BAD = ["", "pid", "Paper", "paper ", "x" * 3000, "--", "paper,lqr", "PAPER"]
CONTROLLERS = ["paper", "paper-eps", "lqr", "olfati-saber", "hauser", "flatness", "teel", "bounded"]
#: the laws defined only for |theta| < pi/2
HALF_PLANE = ("paper", "paper-eps")
FOLDER_BAD = ["{file}", "{root}/fifo", "{missing}", "", "/dev/null", "{root}/nul\0byte"]
SCHEDULER_BAD = [
    "",
    "--",
    "tcp://",
    "tcp://:8786",
    "tcp://host:0",
    "tcp://host:99999",
    "foo bar",
    "http://x:1",
    "tcp://[::1",
    "tcp://h:port",
    "tcp://h:1:2",
    "inproc://",
    "x" * 3000,
]


def file_bad(suffix: str) -> list[str]:
    return [
        "{dir}",
        f"{{root}}/folder{suffix}",
        f"{{root}}/fifo{suffix}",
        f"{{missing}}/x{suffix}",
        "{root}/x.txt",
        "",
        "/dev/null",
        "{root}/noext",
        f"{{root}}/nul\0{suffix}",
    ]


@dataclass
class Opt:
    """An option: values valid on their own (cross-option rules apart), values never valid."""

    valid: list = field(default_factory=list)
    invalid: list = field(default_factory=list)
    flag: bool = False
    required: bool = False  # the command fails without it
    always: bool = False  # always given (the default would make a valid run slow)


def number(valid, bad=NUM_BAD, **kw):
    return Opt(valid=list(valid), invalid=list(bad), **kw)


FLAG = Opt(valid=[None], invalid=["=1", "=yes"], flag=True)
RUN = {
    "--out": Opt(valid=["{fresh}"], invalid=FOLDER_BAD),
    "--resume": FLAG,
    "--overwrite": FLAG,
    "--no-progress": FLAG,
    "--scheduler": Opt(valid=[], invalid=SCHEDULER_BAD),
    "--chunk-size": number(["1", "2", "1000"], POSINT_BAD),
}
BOX = Opt(
    valid=["x=-1:1", "theta=-1:1,y=0:1", "theta_dot=-0.5:0.5", " x = -1 : 1 "],
    invalid=[
        "",
        "q=1:2",
        "x=1:0",
        "theta=-2:2",
        "x=a:b",
        "x=1",
        "x",
        "x=nan:1",
        "x=-inf:1",
        "x=1:2:3",
        "=1:2",
        "x=1:1",
        "theta=-1.5708:1.5708",
        "x=-1:1," * 500,
    ],
)


#: the flags of the option groups' fields (pvtol.cli._common.add_simulation_options) on the commands
#: other than simulate, by group: values valid with any other option of those commands (adaptive
#: methods only, so that no --dt is ever valid)
GROUP_FLAGS = {
    "plant": {
        "--eps": number(["0", "0.3"]),
        "--gravity": number(["1", "0.5"], POS_BAD),
        "--drag": number(["0", "0.1"], NONNEG_BAD),
    },
    "integration": {
        "--method": Opt(
            valid=["dop853", "dopri5", "DOP853", "RK45"], invalid=["euler", "", "Radau", "LSODA", "RK23", "--"]
        ),
        "--rtol": number(["1e-6", "1e-8"], POS_BAD + ["1e-14"]),
        "--atol": number(["1e-10", "1e-8", "0"], NONNEG_BAD),
        "--dt": Opt(valid=[], invalid=POS_BAD + ["0.01"]),  # the step of rk4: refused for the others
        "--first-step": number(["1e-3", "1e-4"], POS_BAD),
        "--max-steps": number(["100000"], POSINT_BAD + ["1" + "0" * 16]),
        "--exact-outputs": FLAG,
    },
    "outcomes": {
        "--converge-tol": number(["1e-3", "0.1"], POS_BAD),
        "--settle-tol": number(["1e-2", "0.5"], POS_BAD),
        "--diverge-bound": number(["1e6", "1e12"], POS_BAD),
    },
}


def group_flags(*groups, **given) -> dict:
    """The GROUP_FLAGS of groups, with a command's own entries (given by flag, "-" for "_") in place."""
    out = {flag: opt for group in groups for flag, opt in GROUP_FLAGS[group].items()}
    out.update({"--" + k.replace("_", "-"): v for k, v in given.items()})
    return out


def _f(v, default):
    return default if v is None else float(v)


def _grid_ok(t_final, dt_out) -> bool:
    """pvtol.simulation.output_grid's rule: dt_out <= t_final, at most 1e7 output times."""
    return dt_out <= t_final and t_final / dt_out * (1 - 1e-12) + 1 <= 10_000_000


def _theta_out(x0_text) -> bool:
    return x0_text is not None and not abs(float(x0_text.split(",")[2])) < HALF_PI


AIRCRAFT_BAD = [
    "",
    "--",
    "bogus",
    "Ducted-Fan",
    "m=4,J=0.0475",
    "J=1,r=1",
    "m=4,J=0.0475,r=0.25,q=1",
    "m=-4,J=0.0475,r=0.25",
    "m=0,J=1,r=1",
    "m=nan,J=1,r=1",
    "m=4,J=abc,r=1",
    "m=4,J=1,r=0",
    "m=4,J=1,r=-inf",
    "m=4,J=inf,r=1",
    "m=4,m=4,J=1,r=1",
    "m=4,,J=1,r=1",
    "m=4;J=1;r=1",
    "m=1,J=1,r=1,c=-1",
    "m=1,J=1,r=1,g=0",
    "m=1,J=1,r=1,L=0",
    "m=1e-300,J=1e300,r=1e-300",
    "m=1,J=1,r=1,L=1e999",
    "=1,m=1,J=1,r=1",
    "x" * 3000,
]


def _no_lateral_force(spec: str) -> bool:
    """Whether an aircraft of the table has r = inf (then a lateral-force limit is refused)."""
    return spec == "quadrotor-plane" or "r=inf" in spec.replace(" ", "")


def simulate_invalid(o: dict) -> bool:
    ctrl = o.get("--controller", "paper")
    aircraft = o.get("--aircraft")
    if "--lateral-per-thrust" in o and (aircraft is None or _no_lateral_force(aircraft) or "--u2-per-u1" in o):
        return True
    if aircraft is not None and ("--eps" in o or "--gravity" in o or "--drag" in o):  # they come from the aircraft
        return True
    noisy = "--noise" in o and any(float(v) for v in o["--noise"].split(","))
    if _f(o.get("--hold"), 0.0) == 0 and (noisy or _f(o.get("--delay"), 0.0) > 0):  # they need a sampled law
        return True
    lo, hi = (o.get("--u-min", "-inf,-inf").split(","), o.get("--u-max", "inf,inf").split(","))
    if any(float(a) >= float(b) for a, b in zip(lo, hi)):
        return True
    method = o.get("--method", "dop853")
    method = {"RK4": "rk4", "DOP853": "dop853", "RK45": "dopri5"}.get(method, method)  # the table's other spellings
    t_final = _f(o.get("--t-final"), 20.0)
    return (
        (o.get("--gains") is not None and ctrl != "paper")
        or ("--dt" in o and method != "rk4")
        or (method == "rk4" and _f(o.get("--dt"), 1e-3) > t_final)  # rk4's step, given or its default
        or _f(o.get("--rtol"), 1e-8) < 1e-13  # refused for rk4 too, which ignores it
        or not _grid_ok(t_final, _f(o.get("--dt-out"), 0.01))
        or (ctrl in HALF_PLANE and _theta_out(o.get("--x0")))
    )


def _value(text: str) -> float:
    """A number of the table, possibly a multiple of pi ("-pi/4")."""
    return float(eval(text.strip().replace("pi", repr(math.pi))))


def roa_invalid(o: dict) -> bool:
    axes = o["--axes"].split(",")
    fixed = {k.strip(): _value(v) for k, v in (p.split("=") for p in o["--fixed"].split(","))} if "--fixed" in o else {}
    ranges = [tuple(_value(v) for v in r.split(":")) for r in o["--ranges"].split(",")]
    theta = {"theta": 1.0471975511965976, **fixed}.get("theta")
    if "theta" in axes:  # cell centres in (lo, hi): is any inside |theta| < pi/2?
        lo, hi = ranges[axes.index("theta")]
        inside = lo < HALF_PI and hi > -HALF_PI
    else:
        inside = abs(theta) < HALF_PI
    return (
        bool(set(fixed) & set(axes))
        or _f(o.get("--converge-tol"), 1e-3) >= _f(o.get("--settle-tol"), 1e-2)
        or (o.get("--controller", "paper") in HALF_PLANE and not inside)
    )


#: the sweep parameters that must be > 0, >= 0
SWEEP_POSITIVE, SWEEP_NONNEGATIVE = ("gravity", "g_nominal", "u2_max"), ("hold", "noise", "delay")


def sweep_invalid(o: dict) -> bool:
    param, ctrl = o["PARAM"], o.get("--controller", "paper")
    ends = (float(o["--from"]), float(o["--to"]))
    count = (ends[1] - ends[0]) / float(o["--step"]) + 1
    if (
        not count <= 10_001
        or (param in SWEEP_POSITIVE and ends[0] <= 0)
        or (param in SWEEP_NONNEGATIVE and ends[0] < 0)
    ):
        return True
    lo = [x if param == "u1_min" else _f(o.get("--u1-min"), -math.inf) for x in ends]
    hi = [x if param == "u1_max" else _f(o.get("--u1-max"), math.inf) for x in ends]
    return (
        any(a >= b for a, b in zip(lo, hi))
        or (param in ("noise", "delay") and _f(o.get("--hold"), 0.01) == 0 and ends[1] > 0)
        or (param in ("gravity", "g_nominal") and ctrl not in HALF_PLANE)
        or (ctrl in HALF_PLANE and _theta_out(o.get("--x0")))
    )


def margin_invalid(o: dict) -> bool:
    return o.get("--controller", "paper") in ("hauser", "flatness")  # dynamic: no static gain to linearize


def lyapunov_invalid(o: dict) -> bool:
    return not _grid_ok(float(o["--t-final"]), _f(o.get("--dt-out"), 0.02))


def reproduce_invalid(o: dict) -> bool:
    return not _grid_ok(float(o["--t-final"]), float(o["--dt-out"]))


@dataclass
class Command:
    options: dict
    invalid_when: object = None  # cross-option rule: a dict of the valid values -> bool
    joint: tuple = ()  # options whose valid values are drawn together
    joint_values: tuple = ()
    valid_percent: int = 10  # share of all-valid cases in the large run (cost)


SPECS: dict[str, Command] = {
    "simulate": Command(
        {
            "--x0": Opt(
                valid=[
                    "0,0,0,0,0,0",
                    "2,4,1.0471975511965976,3,1,1",
                    "-1,0.5,0.2,0,0,0",
                    "1e-300,0,0,0,0,0",
                    "0,0,1.5,0,0,0",
                    "0,0,1.6,0,0,0",
                    "0,0,-2,0,0,0",
                ],
                invalid=SIX_BAD,
                required=True,
            ),
            "--eps": number(["0", "0.3", "-0.1", "1e-300", "1e300"]),
            "--model-eps": number(["0", "0.2", "-0.3"]),
            "--t-final": number(["0.5", "1", "2", "1e-300", "1e300"], POS_BAD),
            "--controller": Opt(valid=CONTROLLERS, invalid=NAME_BAD),
            "--gains": Opt(valid=["2,1,2,1,2,1", "3,2,3,2,3,2"], invalid=SIX_BAD + ["2,1,2,1,-2,1", "0,1,2,1,2,1"]),
            "--method": Opt(
                valid=["rk4", "dopri5", "dop853", "RK4", "DOP853", "RK45"],
                invalid=["euler", "", "Radau", "LSODA", "RK23", "--"],
            ),
            "--rtol": number(["1e-6", "1e-8", "1e-14", "1e-300"], POS_BAD),
            "--atol": number(["0", "1e-10", "1e-6"], NONNEG_BAD),
            "--dt": number(["0.01", "0.1", "1e-300"], POS_BAD),
            "--dt-out": number(["0.01", "0.1", "0.5", "1e-300"], POS_BAD),
            "--out": Opt(valid=["{fresh}.csv", "{fresh}.npz", "{fresh}.CSV"], invalid=file_bad(".csv")),
            "--plot": Opt(valid=["{fresh}.png", "{fresh}.svg"], invalid=file_bad(".png") + ["{root}/x.jpg"]),
            "--aircraft": Opt(
                valid=[
                    "ducted-fan",
                    "quadrotor-plane",
                    "m=4,J=0.0475,r=0.25",
                    " m = 1 ,J=0.01,r=0.1,c=0.1,L=0.5",
                    "m=0.03,J=1.4e-5,r=inf,g=9.81",
                ],
                invalid=AIRCRAFT_BAD,
            ),
            "--u2-per-u1": number(["0", "0.5", "10", "1e300"], NONNEG_BAD),
            "--lateral-per-thrust": number(["0", "0.1", "1e-300"], NONNEG_BAD),
            "--gravity": number(["1", "0.5", "9.81"], POS_BAD),
            "--drag": number(["0", "0.1"], NONNEG_BAD),
            "--target": Opt(valid=["0,0", "1,-1", "pi/4,0"], invalid=["1", "1,2,3", "nan,0", "a,0", "", "--", "inf,0"]),
            "--hold": number(["0", "0.01", "0.05"], NONNEG_BAD),
            "--u-min": Opt(valid=["0,-inf", "-10,-10", "-inf,-inf"], invalid=BOUNDS_BAD),
            "--u-max": Opt(valid=["10,10", "inf,inf", "20,inf"], invalid=BOUNDS_BAD),
            "--noise": Opt(
                valid=["0", "0.01", "0,0,0.01,0,0,0"],
                invalid=[v for v in NONNEG_BAD if v != "1,2"] + ["0.1,0.1", "0,0,0,0,0,-1", "0,0,0,0,0,0,0"],
            ),
            "--noise-seed": number(["0", "7"], NONNEGINT_BAD),
            "--delay": number(["0", "0.02"], NONNEG_BAD),
            "--converge-tol": number(["1e-3", "0.1"], POS_BAD),
            "--diverge-bound": number(["1e6", "10"], POS_BAD),
            "--settle-tol": number(["1e-2", "0.5"], POS_BAD),
            "--max-steps": number(["1", "100000"], POSINT_BAD + ["1" + "0" * 16]),
            "--first-step": number(["1e-3", "1e-4"], POS_BAD),
            "--exact-outputs": FLAG,
        },
        simulate_invalid,
        valid_percent=30,
    ),
    "reproduce": Command(
        {
            "--out": Opt(valid=["{fresh}"], invalid=FOLDER_BAD),
            "--t-final": number(["0.5", "1"], POS_BAD + ["1e300"], always=True),
            "--dt-out": number(["0.1", "0.5", "0.05"], POS_BAD + ["1e-300"], always=True),
            "--overwrite": FLAG,
            **group_flags("integration"),
        },
        reproduce_invalid,
        valid_percent=4,
    ),
    "theorem": Command(
        {
            "--n": number(["1", "2", "3"], POSINT_BAD + ["1000000000000000"], always=True),
            "--box": BOX,
            "--seed": number(["0", "7", "9" * 30], NONNEGINT_BAD),
            "--t-final": number(["0.5", "1"], POS_BAD + ["1e308"], always=True),
            **group_flags("integration", "outcomes", diverge_bound=number(["1e6", "1e12"], POS_BAD + ["1e306"])),
            "--n-check": number(["0", "1"], NONNEGINT_BAD, always=True),
            **RUN,
        },
        valid_percent=8,
    ),
    "lyapunov": Command(
        {
            "--n": number(["1", "2"], POSINT_BAD + ["1000000000000000"], always=True),
            "--box": BOX,
            "--seed": number(["0", "7"], NONNEGINT_BAD),
            "--t-final": number(["0.5", "1", "2"], POS_BAD + ["1e300"], always=True),
            "--dt-out": number(["0.02", "0.1", "0.5", "1e-300"], POS_BAD),
            **group_flags("integration", rtol=number(["1e-8", "1e-10"], POS_BAD + ["1e-14"])),
            **RUN,
        },
        lyapunov_invalid,
        valid_percent=8,
    ),
    "margin": Command(
        {
            "--controller": Opt(valid=CONTROLLERS, invalid=NAME_BAD),
            "--out": Opt(valid=["{fresh}"], invalid=FOLDER_BAD),
            "--tol": number(["1e-4", "1e-3"], POS_BAD + ["1", "1e-13", "1e300"]),
            "--eps-far": number(["10", "1000"], POS_BAD + ["1e6", "1e300"]),
            "--overwrite": FLAG,
        },
        margin_invalid,
        valid_percent=10,
    ),
    "sweep": Command(
        {
            "PARAM": Opt(invalid=["mass", "", "EPS", "--"], required=True),
            "--from": Opt(invalid=NUM_BAD, required=True),
            "--to": Opt(invalid=NUM_BAD, required=True),
            "--step": Opt(invalid=POS_BAD + ["1e-300"], required=True),
            "--x0": Opt(valid=["2,4,1.0471975511965976,3,1,1", "0.5,0.5,0.2,0,0,0", "0,0,2,0,0,0"], invalid=SIX_BAD),
            "--n-sample": number(["0", "1", "2"], NONNEGINT_BAD + ["1000000000000000"], always=True),
            "--eps": number(["0", "0.1"]),
            "--hold": number(["0", "0.01"], NONNEG_BAD),
            "--u1-min": number(["-10", "0"], NUM_BAD),
            "--u1-max": number(["10", "5"], NUM_BAD),
            "--u2-max": number(["1", "10"], POS_BAD),
            "--t-final": number(["1", "2"], POS_BAD, always=True),
            "--converge-tol": number(["1e-3", "0.1"], POS_BAD),
            "--edge-tol": number(["0.01", "0.1"], POS_BAD, always=True),
            "--dense-step": number(["0.02", "0.05"], POS_BAD + ["1e-300"], always=True),
            "--seed": number(["0", "3"], NONNEGINT_BAD),
            "--controller": Opt(valid=CONTROLLERS, invalid=NAME_BAD),
            **group_flags("integration"),
            **RUN,
        },
        sweep_invalid,
        joint=("PARAM", "--from", "--to", "--step"),
        joint_values=(
            ("eps", "0", "0.2", "0.1"),
            ("eps", "-0.1", "0.1", "0.1"),
            ("gravity", "0.8", "1.2", "0.2"),
            ("g_nominal", "0.9", "1.1", "0.1"),
            ("hold", "0", "0.02", "0.01"),
            ("u1_min", "-5", "-1", "2"),
            ("u1_max", "3", "5", "1"),
            ("u2_max", "1", "3", "1"),
            ("noise", "0", "0.01", "0.005"),
            ("delay", "0", "0.02", "0.01"),
            ("gravity", "0", "1", "0.5"),
            ("hold", "-0.1", "0.1", "0.1"),
            ("eps", "0", "1", "1e-300"),
            ("eps", "-1e308", "1e308", "1"),
        ),
        valid_percent=6,
    ),
    "roa": Command(
        {
            "--axes": Opt(
                valid=["theta,theta_dot", "x,y", "x_dot,y"],
                invalid=["theta", "theta,theta", "theta,phi", "", "a,b,c", "theta,", "--"],
                required=True,
            ),
            "--ranges": Opt(
                valid=["-1:1,-1:1", "-0.5:0.5,0:1", "-pi/4:pi/4,-1:1", "1.6:3,-1:1"],
                invalid=[
                    "0:1",
                    "1:0,0:1",
                    "a:1,0:1",
                    "-1-1,0:1",
                    "",
                    "nan:1,0:1",
                    "1:2:3,0:1",
                    "pi/0:1,0:1",
                    "1e999:2,0:1",
                    "--",
                    "0:1,0:1,0:1",
                ],
                required=True,
            ),
            "--resolution": number(["2", "3"], POSINT_BAD + ["1", "4001"], always=True),
            "--fixed": Opt(
                valid=["x=0", "y_dot=0.5", "theta=1.6", " x = pi/8 "],
                invalid=["q=1", "x", "x=1,x=2", "x=nan", "=1", "", "x=1e999", "x=abc"],
            ),
            "--t-final": number(["0.5", "1"], POS_BAD, always=True),
            "--controller": Opt(valid=CONTROLLERS, invalid=NAME_BAD),
            **group_flags(
                "plant",
                "integration",
                "outcomes",
                converge_tol=number(["1e-3", "1e-4", "0.05"], POS_BAD),
                settle_tol=number(["1e-2", "0.1"], POS_BAD),
                diverge_bound=number(["1e6", "1e3"], POS_BAD),
            ),
            **RUN,
        },
        roa_invalid,
        valid_percent=8,
    ),
    "compare": Command(
        {
            "--controllers": Opt(
                valid=["paper", "paper,lqr", "teel"],
                invalid=["", "nope", "paper,paper", ",", "paper,nope"],
                always=True,
            ),
            "--cases": Opt(valid=["nominal", "hold=50ms"], invalid=["", "sideways", "nominal,nominal"], always=True),
            "--n-sample": number(["1", "2"], POSINT_BAD + ["1000000000000"], always=True),
            "--roa-resolution": number(["1", "2"], POSINT_BAD + ["100000"], always=True),
            **group_flags("integration"),
            **RUN,
            "--chunk-size": number(["1"], POSINT_BAD + ["2"]),  # a chunk is one (controller, case) pair
        },
        valid_percent=4,
    ),
    "animate": Command(
        {
            "--out": Opt(
                valid=["{fresh}.gif", "{fresh}.html", "{fresh}.GIF"],
                invalid=file_bad(".png") + ["{root}/x.avi"],
                required=True,
            ),
            "--input": Opt(
                valid=[], invalid=["{dir}", "{root}/fifo.npz", "{missing}/x.npz", "{file}", "", "/dev/null"]
            ),
            "--x0": Opt(valid=["2,4,1.0471975511965976,3,1,1", "0,0,0.2,0,0,0", "-1,0.5,0,0,0,0"], invalid=SIX_BAD),
            "--eps": number(["0", "0,0.3", "-0.1"], [v for v in NUM_BAD if v != "1,2"] + ["0,", ",0", "0,nan"]),
            "--controllers": Opt(
                valid=["paper", "teel", "paper,lqr"],
                # a list, like compare's: spaces around a name are allowed, so "paper " is valid
                invalid=[v for v in NAME_BAD if v not in ("paper,lqr", "paper ")] + ["paper,paper", ",", "paper,"],
            ),
            "--t-final": number(["0.5", "1"], POS_BAD, always=True),
            "--dt-out": number(["0.1", "0.25"], POS_BAD + ["1e-300"]),
            "--layout": Opt(valid=["overlay", "side-by-side"], invalid=["", "grid", "Overlay", "--"]),
            "--fps": number(["5", "25"], POS_BAD),
            "--speed": number(["1", "2", "1e-300"], POS_BAD),
            "--trail": number(["0", "3", "1e300"], NONNEG_BAD),
            "--max-frames": number(["1", "2", "3"], POSINT_BAD, always=True),
            "--dpi": number(["10", "20"], POS_BAD + ["1e300", "1"], always=True),
            "--no-inputs": FLAG,
            "--no-progress": FLAG,
            **group_flags("integration"),
        },
        valid_percent=10,
    ),
    # run with PVTOL_CACHE_DIR in the fuzz's own folder (see cache_dir_of): --clear removes nothing real
    "cache": Command({"--clear": FLAG}, valid_percent=30),
}

#: options that do not exist (and near misses of ones that do)
UNKNOWN = [
    ["--bogus", "1"],
    ["--T-FINAL", "1"],
    ["-q"],
    ["extra"],
    ["--"],
    ["--t-finall", "1"],
    ["-"],
    ["--no-progres"],
    ["--out=x", "--out=y"],
]


def option_specs(command: str) -> dict:
    """The parser's options of a command: option string (or PARAM) -> action."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for a in sub.choices[command]._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        out[a.option_strings[-1] if a.option_strings else a.metavar] = a
    return out


# ---------------------------------------------------------------- the parser and the table agree


def test_every_option_is_fuzzed():
    """The table covers every option of every command (a new option must be added here), and
    each command's VALUE_OPTIONS (the options whose value may start with '-') are exactly the
    options that take a value."""
    import importlib

    assert set(SPECS) == set(COMMANDS)
    for command in COMMANDS:
        actions = option_specs(command)
        assert set(actions) == set(SPECS[command].options), (command, set(actions) ^ set(SPECS[command].options))
        for name, spec in SPECS[command].options.items():
            a = actions[name]
            assert spec.flag == (a.nargs == 0), (command, name)
            assert spec.required == a.required, (command, name)
            assert spec.invalid or spec.flag, (command, name)
        takes_value = {n for n, a in actions.items() if a.option_strings and a.nargs != 0}
        assert set(importlib.import_module(f"pvtol.cli.{command}").VALUE_OPTIONS) == takes_value, command


# ---------------------------------------------------------------- drawing a case


@st.composite
def cases(draw, command: str, valid_percent: int):
    """(argv template, valid: True / False, what was done) for one command."""
    spec = SPECS[command]
    chosen = {}
    if spec.joint:
        chosen.update(zip(spec.joint, draw(st.sampled_from(spec.joint_values))))
    for name, opt in spec.options.items():
        if name in chosen or not opt.valid:
            continue
        if opt.required or opt.always or draw(st.booleans()):
            chosen[name] = draw(st.sampled_from(opt.valid))
    # hypothesis favours 0 and the bounds of a range: scrambled, they keep the share of (costly) valid cases
    u = (draw(st.integers(0, 2**32 - 1)) + 12345) * 2654435761 % 2**32 / 2**32
    n_bad = 0 if u * 100 < valid_percent else draw(st.integers(1, 2))
    notes = []
    dropped, doubled, extra, dangling = set(), [], [], None
    values = dict(chosen)
    for _ in range(n_bad):
        kind = draw(st.sampled_from(["value"] * 6 + ["unknown", "twice", "missing", "dangling"]))
        if kind == "value":
            name = draw(st.sampled_from([n for n, o in spec.options.items() if o.invalid]))
            values[name] = draw(st.sampled_from(spec.options[name].invalid))
            notes.append(f"bad {name}")
        elif kind == "unknown":
            extra += draw(st.sampled_from(UNKNOWN))
            notes.append("unknown option")
        elif kind == "twice":
            present = sorted(n for n in values if n != "PARAM" and n not in dropped)
            if not present:
                extra += ["--bogus"]
                continue
            name = draw(st.sampled_from(present))
            doubled.append((name, draw(st.sampled_from(spec.options[name].valid or spec.options[name].invalid))))
            notes.append(f"{name} twice")
        elif kind == "missing":
            # not one given twice: dropping its first copy would leave it once, a valid command
            required = [n for n, o in spec.options.items() if o.required and n not in {d for d, _ in doubled}]
            if not required:
                extra += ["--bogus"]
                continue
            dropped.add(draw(st.sampled_from(required)))
            notes.append("missing required")
        else:
            takes_value = [n for n, o in spec.options.items() if not o.flag and n != "PARAM"]
            if not takes_value:
                extra += ["--bogus"]
                continue
            dangling = draw(st.sampled_from(takes_value))
            notes.append(f"{dangling} without a value")
    both = "--overwrite" in values and "--resume" in values  # replace and continue: refused together
    valid = n_bad == 0 and not both and not (spec.invalid_when and spec.invalid_when(values))
    if not n_bad and not valid:
        notes.append("cross-option rule")
    argv = [command]
    items = [(n, v) for n, v in values.items() if n not in dropped] + doubled
    if "PARAM" in values and "PARAM" not in dropped:
        argv.append(values["PARAM"])
    items = [it for it in items if it[0] != "PARAM"]
    for name, value in draw(st.permutations(items)):
        opt = spec.options[name]
        if opt.flag:
            argv.append(name if value is None else name + value)
        elif draw(st.booleans()):
            argv.append(f"{name}={value}")
        else:
            argv += [name, value]
    argv += extra
    if dangling:
        argv.append(dangling)
    return argv, valid, notes


# ---------------------------------------------------------------- running a case


def _library_names(command: str) -> list[re.Pattern]:
    """The library's spellings of this command's options that a message must not show
    (t_final for --t-final): the multi-word ones, which are never ordinary words."""
    return [
        re.compile(rf"(?<![\w-]){a.dest}(?![\w-])")
        for a in option_specs(command).values()
        if a.option_strings and "_" in a.dest
    ]


@contextlib.contextmanager
def cache_dir_of(command: str):
    """For `pvtol cache`, a compiled-code cache folder of its own (an empty one in the current
    folder), so that `--clear` never deletes the cache every other run (and user) relies on."""
    if command != "cache":
        yield
        return
    import os

    old = os.environ.get("PVTOL_CACHE_DIR")
    os.environ["PVTOL_CACHE_DIR"] = os.path.abspath("compiled-code-cache")
    try:
        yield
    finally:
        if old is None:
            del os.environ["PVTOL_CACHE_DIR"]
        else:
            os.environ["PVTOL_CACHE_DIR"] = old


def run_case(argv: list[str], valid: bool, notes, tally: Tally, command: str) -> None:
    shown = " ".join(repr(a) if (" " in a or not a) else a for a in argv)
    shown = shown if len(shown) < 400 else shown[:400] + "..."
    case = f"pvtol {shown}   [{'valid' if valid else ', '.join(notes)}]"
    out, err = io.StringIO(), io.StringIO()
    tally.case("valid" if valid else "invalid")
    with (
        warnings.catch_warnings(record=True) as caught,
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        cache_dir_of(command),
    ):
        warnings.simplefilter("always")
        try:
            with time_limit():
                code = main(list(argv))
        except CaseTimeout as exc:
            return tally.fail("hang", case, str(exc))
        except BaseException as exc:
            return tally.fail("traceback", case, f"{type(exc).__name__}: {exc}"[:2000], type(exc).__name__)
    stdout, stderr = out.getvalue(), err.getvalue()
    ours = [w for w in caught if "/pvtol/" in str(w.filename).replace("\\", "/")]
    if ours:
        tally.fail("warning", case, f"{ours[0].category.__name__}: {ours[0].message} ({ours[0].filename})")
    if "Traceback" in stderr:
        return tally.fail("traceback", case, stderr[-2000:])
    if ": warning: " in stderr:
        tally.fail("warning", case, stderr[-600:])
    if valid:
        if code != 0:
            tally.fail("error_on_valid", case, f"exit {code}: {stderr.strip()[-600:]}")
        elif "error:" in stderr:
            tally.fail("bad_message", case, f"exit 0 but stderr: {stderr.strip()[-600:]}")
        return None
    if code == 0:
        return tally.fail("exit0_on_invalid", case, f"stdout: {stdout[-300:]!r}")
    if code != 2:
        return tally.fail("wrong_exit", case, f"exit {code}: {stderr[-600:]}")
    line = stderr.rstrip("\n")
    problems = []
    if stderr.count("\n") != 1 or not stderr.endswith("\n"):
        problems.append("not exactly one line")
    if not re.match(rf"^pvtol( {command})?: error: \S", line):
        problems.append("not 'pvtol COMMAND: error: ...'")
    if len(line) > 500:
        problems.append(f"{len(line)} characters long")
    if stdout:
        problems.append("printed to stdout")
    prose = re.sub(r"valid: [^;]*", "", line)  # lists of choices (sweep's parameters are named u1_min, ...)
    named = [p.pattern for p in _library_names(command) if p.search(prose)]
    if named:
        problems.append(f"names a library argument ({named[0]}), not the option")
    if problems:
        tally.fail("bad_message", case, f"{'; '.join(problems)}: {stderr[:700]!r}")
    return None


# ---------------------------------------------------------------- the tests

_QUIET = [
    HealthCheck.too_slow,
    HealthCheck.function_scoped_fixture,
    HealthCheck.data_too_large,
    HealthCheck.filter_too_much,
]


def _fuzz(command: str, hostile, n: int, strict: bool) -> Tally:
    tally = Tally("cli", strict=strict)
    percent = SPECS[command].valid_percent  # the smallest valid run of each: test_a_valid_run_exits_0
    extra = {} if strict else {"database": None, "phases": [Phase.explicit, Phase.generate]}

    @settings(max_examples=n, deadline=None, suppress_health_check=_QUIET, **extra)
    @given(cases(command, percent))
    def one(case):
        argv, valid, notes = case
        try:
            with hostile.workdir():
                run_case([hostile.expand(a) for a in argv], valid, notes, tally, command)
        finally:
            hostile.cleanup()

    one()
    return tally


@pytest.mark.parametrize("command", COMMANDS)
def test_cli_fuzz(command, hostile):
    """FUZZ_DEFAULT cases per command; the first failure fails the test (shrunk by hypothesis)."""
    tally = _fuzz(command, hostile, FUZZ_DEFAULT, strict=True)
    assert tally.counts["cases"] >= FUZZ_DEFAULT


@pytest.mark.fuzz
@pytest.mark.parametrize("command", COMMANDS)
def test_cli_fuzz_large(command, hostile):
    """The large run: FUZZ_CASES cases over all commands, every failure counted (see conftest.py)."""
    quota = -(-FUZZ_CASES // len(COMMANDS))
    tally = _fuzz(command, hostile, quota, strict=False)
    assert tally.counts["cases"] >= quota
    assert not tally.failures(), tally.failures()


# ---------------------------------------------------------------- a valid run of each command, and subprocesses

VALID = {
    "simulate": ["--x0", "-1,0.5,0.2,0,0,0", "--t-final", "1", "--dt-out", "0.5", "--out", "{fresh}.npz"],
    "reproduce": ["--out", "{fresh}", "--t-final", "0.5", "--dt-out", "0.25"],
    "theorem": ["--n", "2", "--t-final", "0.5", "--n-check", "1", "--out", "{fresh}", "--no-progress"],
    "lyapunov": ["--n", "1", "--t-final", "0.5", "--dt-out", "0.1", "--out", "{fresh}", "--no-progress"],
    "margin": ["--controller", "teel", "--out", "{fresh}", "--tol", "1e-3", "--eps-far", "10"],
    "sweep": [
        "eps",
        "--from",
        "0",
        "--to",
        "0.2",
        "--step",
        "0.1",
        "--n-sample",
        "1",
        "--t-final",
        "1",
        "--edge-tol",
        "0.05",
        "--out",
        "{fresh}",
        "--no-progress",
    ],
    "roa": [
        "--axes",
        "theta,theta_dot",
        "--ranges=-1:1,-1:1",
        "--resolution",
        "2",
        "--t-final",
        "0.5",
        "--out",
        "{fresh}",
        "--no-progress",
    ],
    "compare": [
        "--controllers",
        "paper",
        "--cases",
        "nominal",
        "--n-sample",
        "1",
        "--roa-resolution",
        "1",
        "--out",
        "{fresh}",
        "--no-progress",
    ],
    "animate": ["--t-final", "0.5", "--max-frames", "2", "--dpi", "10", "--out", "{fresh}.gif", "--no-progress"],
    "cache": ["--clear"],
}


@pytest.mark.parametrize("command", COMMANDS)
def test_a_valid_run_exits_0(command, hostile):
    """Guard of the fuzz: the smallest valid run of each command passes run_case as valid."""
    tally = Tally("cli-smoke", strict=True)
    run_case([command, *(hostile.expand(a) for a in VALID[command])], True, [], tally, command)
    hostile.cleanup()
    assert tally.counts["valid"] == 1 and not tally.failures()


@pytest.mark.parametrize(
    "argv, code",
    [
        ([], 0),
        (["--bogus"], 2),
        (["nonsense"], 2),
        (["Simulate"], 2),
        (["--version"], 0),
        (["--help"], 0),
        (["simulate=1"], 2),
        (["-"], 2),
    ],
)
def test_top_level(argv, code, hostile):
    """Without a command: a usage error is one line and exit 2; --version, --help and nothing at all
    (which prints the help) exit 0."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(list(argv)) == code
    if code == 2:
        assert err.getvalue().count("\n") == 1 and err.getvalue().startswith("pvtol: error: "), err.getvalue()
        assert out.getvalue() == ""
    else:
        assert err.getvalue() == "" and out.getvalue()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--x0=--"], "--x0: expected one argument"),
        (["simulate", "--x0", "0,0,0,0,0,0", "--eps", "0.1", "--eps", "0.2"], "--eps: given twice"),
        (["theorem", "--n", "1", "--scheduler", "tcp://host:99999"], "--scheduler: "),
        (["simulate", "--x0", "0,0,0,0,0,0", "--t-final", "1e300"], "--dt-out = 0.01 over --t-final = 1e+300"),
    ],
)
def test_in_a_subprocess(argv, needle, hostile):
    """The installed entry point, for real: exit 2, one line on stderr, nothing on stdout."""
    proc = subprocess.run(
        [sys.executable, "-m", "pvtol.cli.main", *argv], capture_output=True, text=True, timeout=300, cwd=hostile.root
    )
    assert proc.returncode == 2 and proc.stdout == "", proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith(f"pvtol {argv[0]}: error: "), proc.stderr
    assert needle in proc.stderr, proc.stderr
