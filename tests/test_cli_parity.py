"""The command line is a complete face of the library (issue 10): every argument of
pvtol.simulate has a flag of the same name and meaning, one number parser (multiples of pi
everywhere), a single run's summary names its status, bare `pvtol` prints the help, every
option has help text, method names are case-insensitive with scipy's names as aliases."""

from __future__ import annotations

import argparse
import csv
import inspect
import math
import warnings

import numpy as np
import pytest

import pvtol
from pvtol import PvtolInputError
from pvtol.cli import simulate as sim_cli
from pvtol.cli.main import COMMANDS, build_parser, main

PAPER_X0 = "2,4,pi/3,3,1,1"

#: arguments of pvtol.simulate that have no flag on purpose, and why
ABSENT = {
    "unknown": "the **kwargs that catches misspelt arguments, not an argument",
    **{group: "an option group: each of its fields is a flag" for group in pvtol.simulation.options.GROUPS},
}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def flags(command: str) -> set[str]:
    return {o for a in subparsers()[1][command]._actions for o in a.option_strings}


def test_every_simulate_argument_has_a_flag():
    have = flags("simulate")
    for name in inspect.signature(pvtol.simulate).parameters:
        if name in ABSENT:
            continue
        flag = sim_cli.FLAG_OF.get(name, "--" + name.replace("_", "-"))
        assert flag in have, f"pvtol.simulate({name}=...) has no flag {flag} in `pvtol simulate`"
    # and the table of exceptions names real arguments only
    assert set(sim_cli.FLAG_OF) <= set(inspect.signature(pvtol.simulate).parameters)


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return np.array(rows[1:], dtype=float)


def test_the_new_flags_mean_what_the_library_means(tmp_path, capsys):
    """One run with every new flag: its CSV is the library's trajectory for the same arguments."""
    out = tmp_path / "run.npz"
    code, stdout, err = run(
        capsys,
        "simulate",
        "--x0",
        PAPER_X0,
        "--t-final",
        "3",
        "--dt-out",
        "0.1",
        "--hold",
        "0.02",
        "--u-min",
        "-5,-inf",
        "--u-max",
        "12,inf",
        "--noise",
        "1e-3",
        "--noise-seed",
        "4",
        "--delay",
        "0.01",
        "--target",
        "0.5,-0.5",
        "--drag",
        "0.2",
        "--gravity",
        "1.1",
        "--u2-per-u1",
        "50",
        "--converge-tol",
        "1e-6",
        "--diverge-bound",
        "1e5",
        "--settle-tol",
        "0.05",
        "--max-steps",
        "50000",
        "--first-step",
        "1e-4",
        "--out",
        str(out),
    )
    assert code == 0, err
    law = pvtol.PaperController(target=(0.5, -0.5))
    ref = pvtol.simulate(
        [2, 4, math.pi / 3, 3, 1, 1],
        3.0,
        controller=law,
        t_eval=np.linspace(0, 3, 31),
        hold=0.02,
        u_min=(-5, -math.inf),
        u_max=(12, math.inf),
        noise=1e-3,
        noise_seed=4,
        delay=0.01,
        drag=0.2,
        gravity=1.1,
        u2_per_u1=50,
        converge_tol=1e-6,
        diverge_bound=1e5,
        settle_tol=0.05,
        max_steps=50000,
        first_step=1e-4,
    )
    got = pvtol.SimulationResult.load(out)
    np.testing.assert_array_equal(got.t, ref.t)
    np.testing.assert_array_equal(got.states, ref.states)
    np.testing.assert_array_equal(got.inputs, ref.inputs)
    assert {k: v for k, v in got.meta.items() if k != "pvtol_version"} == {
        k: v for k, v in ref.meta.items() if k != "pvtol_version"
    }
    assert ref.min_u1 >= -5 and ref.peak_u1 <= 12  # the bounds were applied, so the comparison bites
    assert stdout.startswith(f"{ref.status_names}") and ref.summary() in stdout


def test_each_flag_changes_the_run(capsys):
    """A flag that is parsed but not passed on would leave the summary unchanged."""
    base = ["simulate", "--x0", "0.5,0.5,0.3,0,0,0", "--t-final", "4", "--dt-out", "0.5"]
    _, ref, _ = run(capsys, *base)
    for extra in (
        ["--hold", "0.1"],
        ["--u-max", "1.0,inf"],
        ["--u-min", "0.9,-inf"],
        ["--drag", "0.5"],
        ["--gravity", "1.3"],
        ["--target", "1,0"],
        ["--hold", "0.05", "--noise", "0.01"],
        ["--hold", "0.05", "--delay", "0.1"],
        ["--converge-tol", "0.5"],
        ["--diverge-bound", "0.5"],
        ["--max-steps", "3"],
    ):
        code, out, err = run(capsys, *base, *extra)
        assert code == 0 and out != ref, (extra, err)


def test_exact_outputs_is_interpolate_false(tmp_path, capsys):
    """--exact-outputs: each output reached by an exact step, as pvtol.simulate(interpolate=False)."""
    outs = {}
    for name, extra in (("dense", []), ("exact", ["--exact-outputs"])):
        outs[name] = tmp_path / f"{name}.npz"
        code, _, err = run(
            capsys, "simulate", "--x0", PAPER_X0, "--t-final", "3", "--dt-out", "0.1", *extra, "--out", str(outs[name])
        )
        assert code == 0, err
    grid = np.linspace(0, 3, 31)
    for name, interpolate in (("dense", True), ("exact", False)):
        ref = pvtol.simulate([2, 4, math.pi / 3, 3, 1, 1], 3.0, t_eval=grid, interpolate=interpolate)
        np.testing.assert_array_equal(pvtol.SimulationResult.load(outs[name]).states, ref.states)
    dense, exact = (pvtol.SimulationResult.load(outs[k]).states for k in ("dense", "exact"))
    assert not np.array_equal(dense, exact) and np.allclose(dense, exact, rtol=1e-5, atol=1e-6)


def test_noise_takes_one_or_six_values(capsys):
    base = ["simulate", "--x0", "0.5,0.5,0.3,0,0,0", "--t-final", "2", "--hold", "0.05"]
    _, one, _ = run(capsys, *base, "--noise", "0.01")
    _, six, _ = run(capsys, *base, "--noise", "0.01,0.01,0.01,0.01,0.01,0.01")
    assert one == six
    code, _, err = run(capsys, *base, "--noise", "0.01,0.01")
    assert code == 2 and "--noise: expected one number or 6" in err


def test_aircraft_reads_the_new_times_and_limits_in_si(capsys):
    """--hold, --delay in seconds, --u-min/--u-max in N and N m, --target in m with --aircraft."""
    ac = pvtol.Aircraft.preset("ducted-fan")
    x0_si = [1, 2, 0.3, 0, 0, 0]
    code, out, err = run(
        capsys,
        "simulate",
        "--aircraft",
        "ducted-fan",
        "--x0",
        "1,2,0.3,0,0,0",
        "--t-final",
        "3",
        "--hold",
        "0.03",
        "--u-min",
        "0,-inf",
        "--u-max",
        "60,inf",
        "--target",
        "0.5,1",
    )
    assert code == 0, err
    law = pvtol.controllers.make("paper")
    from dataclasses import replace

    law = replace(law, model=pvtol.Params(eps=ac.eps), target=tuple(ac.state_from_si([0.5, 1, 0, 0, 0, 0])[:2]))
    t = ac.time_from_si(np.arange(0, 3.0001, 0.01))
    ref = pvtol.simulate(
        ac.state_from_si(x0_si),
        float(ac.time_from_si(3.0)),
        **ac.plant_kwargs(),
        controller=law,
        t_eval=t,
        hold=float(ac.time_from_si(0.03)),
        u_min=np.array([0, -math.inf]) / ac.input_scale,
        u_max=np.array([60, math.inf]) / ac.input_scale,
    )
    assert out.strip() == ref.to_si(ac).summary()
    for flag in ("--gravity", "--drag"):
        code, _, err = run(capsys, "simulate", "--aircraft", "ducted-fan", "--x0", "0,0,0,0,0,0", flag, "1")
        assert code == 2 and f"{flag}: the plant's {flag[2:]} comes from --aircraft" in err


def test_lateral_per_thrust_without_a_lateral_force_names_the_options(capsys):
    """An aircraft with r = inf has no lateral force to limit: the message names the option once
    and points to the command's own --u-max, not the library's u_max (a fuzz case)."""
    code, _, err = run(
        capsys, "simulate", "--x0", "0,0,0,0,0,0", "--aircraft", "quadrotor-plane", "--lateral-per-thrust", "0"
    )
    assert code == 2
    assert err.count("--lateral-per-thrust") == 1 and "no lateral force" in err
    assert "--u-max instead" in err and "u_max" not in err
    with pytest.raises(pvtol.PvtolInputError, match=r"bound its rolling moment with u_max instead"):
        pvtol.Aircraft.preset("quadrotor-plane").u2_per_u1(0.1)  # in Python, the argument's own name


# -- one number parser


@pytest.mark.parametrize(
    "text, value",
    [
        ("pi", math.pi),
        ("-pi/2", -math.pi / 2),
        ("3pi/4", 3 * math.pi / 4),
        ("0.5*pi", math.pi / 2),
        ("2*pi/3", 2 * math.pi / 3),
        ("PI/3", math.pi / 3),
        ("-1.5", -1.5),
        (" 1e-3 ", 1e-3),
    ],
)
def test_one_number_parser(text, value):
    from pvtol._validate import number_text
    from pvtol.cli import _common, roa

    assert number_text(text) == value
    assert _common.number(text) == value and roa.value(text) == value
    assert _common.numbers(2)(f"{text},{text}") == (value, value)


@pytest.mark.parametrize(
    "text", ["nan", "inf", "-inf", "1e999", "pi/0", "*pi", "pipi", "2pi3", "abc", "", "١", "1e٣", "٣pi", "pi/٢", "１"]
)
def test_one_number_parser_refuses(text):
    from pvtol._validate import number_text

    with pytest.raises(ValueError):
        number_text(text)


def test_x0_with_pi_on_every_command_that_takes_it(tmp_path, capsys):
    """sweep --help shows 2,4,pi/3,3,1,1: simulate, sweep and animate read it, and --box too."""
    code, out, err = run(capsys, "simulate", "--x0", PAPER_X0, "--t-final", "1")
    assert code == 0 and out.startswith("finished; "), err
    from pvtol.analysis.theorem import parse_box

    assert parse_box("theta=-pi/3:pi/3")["theta"] == (-math.pi / 3, math.pi / 3)
    parser, subs = subparsers()
    for command in ("sweep", "animate"):
        action = next(a for a in subs[command]._actions if "--x0" in a.option_strings)
        assert action.type(PAPER_X0) == (2, 4, math.pi / 3, 3, 1, 1)


# -- summaries


def test_a_single_run_names_its_status_a_batch_counts():
    one = pvtol.simulate(pvtol.PAPER_X0, 1.0)
    assert one.summary().startswith("finished; final |state| ")
    early = pvtol.simulate([1e-4, 0, 0, 0, 0, 0], 5.0, converge_tol=1e-3)
    assert early.summary().startswith("converged at t = 0;")
    batch = pvtol.simulate([pvtol.PAPER_X0, [0, 0, 0, 0, 0, 0]], 1.0)
    assert batch.summary().startswith("finished 2; ")
    ac = pvtol.Aircraft.preset("ducted-fan")
    si = pvtol.simulate(ac.state_from_si([0, 0, 0.1, 0, 0, 0]), 1.0, **ac.plant_kwargs()).to_si(ac)
    assert si.summary().startswith("finished; aircraft ")


# -- bare pvtol, help everywhere


def test_bare_pvtol_prints_the_help(capsys):
    code, out, err = run(capsys)
    assert code == 0 and err == ""
    assert out.startswith("usage: pvtol") and all(name in out for name in COMMANDS)


def _all_parsers():
    parser, subs = subparsers()
    return [("pvtol", parser)] + list(subs.items())


def test_every_option_has_help_text():
    for name, p in _all_parsers():
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                assert all(c.help for c in a._choices_actions), name
                continue
            what = "/".join(a.option_strings) or a.metavar or a.dest
            assert a.help and a.help.strip() and not a.help.strip().startswith("("), (name, what, a.help)


def test_compare_chunk_size_says_what_a_chunk_is():
    _, subs = subparsers()
    action = next(a for a in subs["compare"]._actions if "--chunk-size" in a.option_strings)
    assert "(controller, case) pair" in action.help and "trajector" not in action.help


# -- method names


@pytest.mark.parametrize(
    "given, canonical",
    [
        ("dop853", "dop853"),
        ("DOP853", "dop853"),
        ("Dop853", "dop853"),
        ("RK45", "dopri5"),
        ("rk45", "dopri5"),
        ("DOPRI5", "dopri5"),
        ("RK4", "rk4"),
        ("Rk4", "rk4"),
    ],
)
def test_method_aliases(given, canonical):
    from pvtol.integrators import METHODS

    assert METHODS.resolve(given) == canonical
    dt = {"dt": 0.01} if canonical == "rk4" else {}
    a = pvtol.simulate(pvtol.PAPER_X0, 1.0, method=given, **dt)
    b = pvtol.simulate(pvtol.PAPER_X0, 1.0, method=canonical, **dt)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.meta["method"] == canonical
    s1 = pvtol.step(np.zeros(6), [1.0, 0.0], 0.01, method=given)
    s2 = pvtol.step(np.zeros(6), [1.0, 0.0], 0.01, method=canonical)
    np.testing.assert_array_equal(s1, s2)


@pytest.mark.parametrize("name", ["Radau", "BDF", "LSODA", "RK23", "euler", "", "dop 853", "rk45 "])
def test_other_methods_are_refused_with_the_valid_names(name):
    with pytest.raises(PvtolInputError) as info:
        pvtol.simulate(pvtol.PAPER_X0, 1.0, method=name)
    msg = str(info.value)
    assert "method" in msg and all(v in msg for v in ("rk4", "dopri5", "dop853", "RK45", "DOP853")), msg


def test_method_aliases_on_the_command_line(capsys):
    code, out_alias, err = run(capsys, "simulate", "--x0", PAPER_X0, "--t-final", "1", "--method", "RK45")
    assert code == 0, err
    _, out, _ = run(capsys, "simulate", "--x0", PAPER_X0, "--t-final", "1", "--method", "dopri5")
    assert out_alias == out
    code, out, err = run(capsys, "simulate", "--x0", PAPER_X0, "--method", "Radau")
    assert code == 2 and err.count("\n") == 1 and "--method" in err and "RK45" in err and out == ""
    code, _, err = run(capsys, "simulate", "--x0", PAPER_X0, "--method", "DOP853", "--dt", "0.01")
    assert code == 2 and "--method dop853 is adaptive" in err


def test_nfev_and_the_deprecated_n_evals(tmp_path):
    res = pvtol.simulate([pvtol.PAPER_X0, [0.1, 0, 0, 0, 0, 0]], 2.0)
    assert res.nfev.shape == (2,) and np.all(res.nfev >= 12 * res.n_steps)  # dop853: 12 stages a step
    with pytest.warns(DeprecationWarning, match="nfev"):
        old = res.n_evals
    np.testing.assert_array_equal(old, res.nfev)
    path = res.save(tmp_path / "r.npz")
    back = pvtol.SimulationResult.load(path)
    np.testing.assert_array_equal(back.nfev, res.nfev)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        np.testing.assert_array_equal(back.n_evals, res.nfev)
