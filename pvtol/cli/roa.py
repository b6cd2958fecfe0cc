"""`pvtol roa`: the region of attraction over a 2-D slice of the state space.

    pvtol roa --axes theta,theta_dot --ranges=-pi/2:pi/2,-5:5 --resolution 400 --eps 0.3

writes to --out: summary.json, roa.npz (outcome codes, settling times, peak |u1|, |u2| on the
R × R grid of cell centres), roa_outcomes.png, roa_settling.png and report.md.
"""

from __future__ import annotations

import argparse

from .._validate import _show, number_text
from ._common import (
    RUN_VALUE_OPTIONS,
    add_run_options,
    add_simulation_options,
    controller_names,
    named,
    positive,
    positive_int,
    run_options,
    simulation_flags,
    simulation_options,
    wrote,
)

#: the option groups whose fields are flags of this command
GROUPS = ("plant", "integration", "outcomes")
VALUE_OPTIONS = (
    "--axes",
    "--ranges",
    "--resolution",
    "--fixed",
    "--t-final",
    "--controller",
    *simulation_flags(GROUPS),
    *RUN_VALUE_OPTIONS,
)

FILES = {
    "summary.json": "the slice, counts per outcome, converged fraction, settling and peak statistics, settings; "
    "the run record",
    "report.md": "this report",
    "roa.npz": "outcome codes, settling times, peak |u1|, |u2| on the R x R grid of cell centres",
    "roa_outcomes.png": "the outcome of every cell",
    "roa_settling.png": "the settling time of every converged cell",
}


def value(text: str) -> float:
    """A finite number, or a multiple of pi: pi, -pi/2, 3pi/4, 0.5*pi (the parser of every command)."""
    try:
        return number_text(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def axes_list(text: str) -> tuple[str, ...]:
    parts = tuple(p.strip() for p in text.split(","))
    if len(parts) != 2 or "" in parts:
        raise argparse.ArgumentTypeError(
            f"expected two comma-separated state names such as theta,theta_dot; got {_show(text)}"
        )
    return parts


def ranges_list(text: str) -> tuple[tuple[float, float], ...]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected two ranges A:B,C:D (one per axis), got {_show(text)}")
    out = []
    for p in parts:
        ends = p.split(":")
        if len(ends) != 2 or "" in (e.strip() for e in ends):
            raise argparse.ArgumentTypeError(
                f"range {_show(p)} is malformed: write LOW:HIGH, e.g. -1.5:1.5 or -pi/2:pi/2"
            )
        out.append((value(ends[0]), value(ends[1])))
    return tuple(out)


def fixed_list(text: str) -> dict[str, float]:
    out = {}
    for p in (q.strip() for q in text.split(",")):
        name, sep, v = p.partition("=")
        if not sep or not name.strip() or not v.strip():
            raise argparse.ArgumentTypeError(f"{_show(p)} is malformed: write NAME=VALUE[,NAME=VALUE...], e.g. x=0,y=1")
        name = name.strip()
        if name in out:
            raise argparse.ArgumentTypeError(f"{name} is given twice")
        out[name] = value(v)
    return out


def add_parser(sub) -> None:
    from ..analysis.roa import DEFAULTS, MAX_RESOLUTION
    from ..model import STATE_NAMES

    p = sub.add_parser(
        "roa",
        allow_abbrev=False,
        help="region-of-attraction map over a 2-D slice of the state space",
        description="Sweep two of the six states over an R x R grid of cell centres (the other four "
        "fixed, default the paper's x0 = (2, 4, pi/3, 3, 1, 1)), simulate each cell with "
        "an early stop once |state| < converge-tol, and classify it: converged, diverged, "
        "left_domain (|theta| reached pi/2 on the way), undecided (neither by t-final), "
        "outside_domain (the initial state is outside the law's domain: not simulated). "
        "Writes summary.json, roa.npz, roa_outcomes.png, roa_settling.png and report.md.",
    )
    p.add_argument(
        "--axes",
        type=axes_list,
        required=True,
        metavar="NAME,NAME",
        help=f"the two swept states, from: {', '.join(STATE_NAMES)}",
    )
    p.add_argument(
        "--ranges",
        type=ranges_list,
        required=True,
        metavar="A:B,C:D",
        help="their ranges (the map's edges); numbers or multiples of pi; write --ranges=-pi/2:pi/2,-5:5 "
        "when the first starts with -pi",
    )
    p.add_argument(
        "--resolution",
        type=positive_int,
        default=100,
        metavar="R",
        help=f"cells per axis, 2 ... {MAX_RESOLUTION} (default: %(default)s)",
    )
    # the simulation's flags: every field of these groups (pvtol.simulation.options), the map's defaults
    add_simulation_options(p, GROUPS, defaults={**DEFAULTS, "eps": 0.0})
    p.add_argument(
        "--fixed",
        type=fixed_list,
        default={},
        metavar="NAME=VALUE,...",
        help="values of states that are not swept (default: the paper's x0)",
    )
    p.add_argument(
        "--t-final",
        type=positive,
        default=DEFAULTS["t_final"],
        metavar="T",
        help="horizon; cells neither converged nor diverged by then are undecided (default: %(default)s)",
    )
    p.add_argument(
        "--controller",
        type=named("controller", controller_names),
        default="paper",
        metavar="NAME",
        help=f"controller: {', '.join(controller_names())} (default: paper)",
    )
    add_run_options(p, "roa", DEFAULTS["chunk_size"])
    p.set_defaults(run=run)


def run(args) -> int:
    from ..analysis.roa import plan_map, run_map
    from ..analysis.runner import write_npz

    # every argument checked before the folder is made or anything runs
    plan = plan_map(
        args.axes,
        args.ranges,
        args.resolution,
        fixed=args.fixed,
        controller=args.controller,
        t_final=args.t_final,
        chunk_size=args.chunk_size,
        **simulation_options(args, GROUPS),
    )
    opts = run_options(args)
    folder = opts["folder"]
    m = run_map(plan, **opts)

    print(m.summary_text(), flush=True)
    wrote(write_npz(folder / "roa.npz", m.arrays()))
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(folder, args, m.to_dict(), units=UNITS, files=FILES))
    from ..viz import save_figure
    from ..viz.roa import plot_roa_outcomes, plot_roa_settling

    figs = {"roa_outcomes.png": plot_roa_outcomes, "roa_settling.png": plot_roa_settling}
    for name, plot in figs.items():
        wrote(save_figure(plot(m), folder / name, close=True))
    wrote(write_report(folder, args, m.report(list(figs)), files=FILES))
    return 0
