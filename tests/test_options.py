"""The simulator's options as objects (pvtol.simulation.options): each group validates itself,
the flat keywords are a shorthand routed by the groups' fields and give the same bits, and a field
added to a group reaches simulate, Simulator, the analyses and the command line without being
listed anywhere else."""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
import pytest

import pvtol
from pvtol import Integration, Limits, Outcomes, Plant, PvtolInputError, Sampling
from pvtol.simulation import core
from pvtol.simulation import options as O

X0 = np.array([2, 4, math.pi / 3, 3, 1, 1], dtype=float)


def _same(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True)
        for k in ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times", "plant")
    )


# ---------------------------------------------------------------- the groups themselves


def test_every_flat_keyword_is_a_field_of_exactly_one_group():
    fields = [f.name for cls in O.GROUPS.values() for f in dataclasses.fields(cls)]
    assert len(fields) == len(set(fields)) == len(O.FLAT)
    assert all(O.FLAT[f.name] == name for name, cls in O.GROUPS.items() for f in dataclasses.fields(cls))
    assert set(O.GROUPS) == {"plant", "integration", "sampling", "limits", "outcomes"}
    assert {pvtol.Plant, pvtol.Integration, pvtol.Sampling, pvtol.Limits, pvtol.Outcomes} == set(O.GROUPS.values())


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda: Plant(gravity=0), "gravity must be > 0"),
        (lambda: Plant(drag=-1), "drag must be >= 0"),
        (lambda: Plant(eps=[0.1, 0.2], gravity=[1, 1, 1]), "give each either once or once per trajectory"),
        (lambda: Plant(eps=[]), "eps is empty"),
        (lambda: Integration(method="euler"), "valid: rk4, dopri5, dop853"),
        (lambda: Integration(rtol=1e-14), "below what double precision can deliver"),
        (lambda: Integration(dt=0.1), "dt is the fixed step of method 'rk4'"),
        (lambda: Integration(max_steps=1.5), "max_steps"),
        (lambda: Integration(interpolate=1), "interpolate must be True"),
        (lambda: Sampling(delay=0.1), "give hold > 0"),
        (lambda: Sampling(hold=0.01, noise=[1, 2]), "one standard deviation per state"),
        (lambda: Sampling(hold=-1), "hold"),
        (lambda: Limits(u_min=(1, 0), u_max=(0, 1)), "must be below u_max"),
        (lambda: Limits(u2_per_u1=-1), "u2_per_u1"),
        (lambda: Outcomes(t_eval=[1.0, 0.5]), "strictly increasing"),
        (lambda: Outcomes(t_eval=[-1.0, 0.5]), "t_eval must lie in [0, t_final]"),
        (lambda: Outcomes(settle_tol=0), "settle_tol"),
    ],
)
def test_each_group_refuses_bad_values_with_the_simulators_messages(make, needle):
    with pytest.raises(PvtolInputError, match=None) as info:
        make()
    assert needle in str(info.value)


def test_groups_are_frozen_hashable_when_plain_and_compare_by_value():
    a, b = Integration(method="dopri5", rtol=1e-9), Integration(method="dopri5", rtol=1e-9)
    assert a == b and hash(a) == hash(b) and a != Integration(method="dopri5", rtol=1e-10)
    assert Integration(rtol=1) != Integration(rtol=1.0)  # 1 and 1.0 are told apart, as the reuse key does
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.rtol = 1e-3
    arr = Plant(eps=np.zeros(2000))
    assert arr == arr and arr != Plant(eps=np.zeros(2000))  # an array without a key: identity
    with pytest.raises(TypeError, match="unhashable Plant"):
        hash(arr)


def test_to_dict_is_what_the_meta_records_and_plant_from_aircraft():
    assert Integration(method="RK4").to_dict()["method"] == "rk4"  # the resolved name
    assert Integration(method="rk4").to_dict()["dt"] == 1e-3
    assert Plant(eps=[0.1, 0.2]).to_dict() == {"eps": [0.1, 0.2], "gravity": 1.0, "drag": 0.0}
    assert Sampling(hold=0.01, noise=0.1).to_dict()["noise"] == [0.1] * 6
    fan = pvtol.aircraft_presets()["ducted-fan"]
    assert Plant.from_aircraft(fan) == Plant(**fan.plant_kwargs())
    with pytest.raises(PvtolInputError, match=r"pvtol\.Aircraft"):
        Plant.from_aircraft({"eps": 0.1})


# ---------------------------------------------------------------- simulate and Simulator take them


def test_group_objects_and_flat_keywords_give_the_same_bits_and_meta():
    flat = pvtol.simulate(X0, 3.0, eps=0.3, rtol=1e-9, hold=0.02, u_max=(20, 20), settle_tol=0.05)
    grouped = pvtol.simulate(
        X0,
        3.0,
        plant=Plant(eps=0.3),
        integration=Integration(rtol=1e-9),
        sampling=Sampling(hold=0.02),
        limits=Limits(u_max=(20, 20)),
        outcomes=Outcomes(settle_tol=0.05),
    )
    assert _same(flat, grouped) and flat.meta == grouped.meta
    mixed = pvtol.Simulator(
        t_final=3.0, plant=Plant(eps=0.3), rtol=1e-9, hold=0.02, u_max=(20, 20), settle_tol=0.05
    ).run(X0)
    assert _same(flat, mixed) and flat.meta == mixed.meta
    assert list(flat.meta)[:6] == ["pvtol_version", "state_names", "input_names", "plant", "controller", "method"]


def test_a_group_with_one_of_its_own_flat_keywords_is_refused_and_says_which():
    with pytest.raises(PvtolInputError, match=r"plant= and also eps, a field of Plant"):
        pvtol.Simulator(t_final=1.0, plant=Plant(), eps=0.3)
    with pytest.raises(PvtolInputError, match=r"got integration= and also atol, rtol, fields of Integration"):
        pvtol.simulate(X0, 1.0, integration=Integration(), rtol=1e-9, atol=1e-12)
    with pytest.raises(PvtolInputError, match=r"sampling must be a pvtol.Sampling, got Limits"):
        pvtol.simulate(X0, 1.0, sampling=Limits())
    with pytest.raises(PvtolInputError, match=r"unknown argument.*bogus.*valid: x0, t_final, controller, plant"):
        pvtol.simulate(X0, 1.0, bogus=1)


def test_simulate_reuses_a_simulator_keyed_on_the_groups(monkeypatch):
    monkeypatch.setattr(core, "_RECENT", {})
    pvtol.simulate(X0, 1.0, integration=Integration(rtol=1e-9))
    pvtol.simulate(X0, 1.0, integration=Integration(rtol=1e-9))  # an equal object: the same Simulator
    assert len(core._RECENT) == 1
    pvtol.simulate(X0, 1.0, integration=Integration(rtol=1e-10))
    assert len(core._RECENT) == 2
    assert core._options_key(1.0, {"plant": Plant(eps=np.zeros(5000))}) is None  # an array without a key
    # the key holds the tableau of the group's method, as it does for a flat method name
    key = core._options_key(1.0, {"integration": Integration(method="rk4")})
    assert key[1][1] == id(pvtol.integrators.METHODS["rk4"])


# ---------------------------------------------------------------- a new field reaches every entry point


@dataclasses.dataclass(frozen=True, eq=False)
class _ProbedIntegration(Integration):
    probe_i: float = O.option(0.0, type="nonnegative", metavar="P", help="a field added in a test")

    def to_dict(self) -> dict:
        return {**super().to_dict(), "probe_i": float(self.probe_i)}


@dataclasses.dataclass(frozen=True, eq=False)
class _ProbedOutcomes(Outcomes):
    probe_o: float = O.option(0.0, type="nonnegative", metavar="P", help="a field added in a test")

    def to_dict(self) -> dict:
        return {**super().to_dict(), "probe_o": float(self.probe_o)}


@pytest.fixture
def probed(monkeypatch):
    """A field added to Integration and one to Outcomes, as a developer adds one: in the group only."""
    monkeypatch.setitem(O.GROUPS, "integration", _ProbedIntegration)
    monkeypatch.setitem(O.GROUPS, "outcomes", _ProbedOutcomes)
    monkeypatch.setitem(O.FLAT, "probe_i", "integration")
    monkeypatch.setitem(O.FLAT, "probe_o", "outcomes")
    monkeypatch.setattr(core, "_RECENT", {})


def test_a_new_field_reaches_simulate_and_simulator(probed):
    assert pvtol.Simulator(t_final=1.0, probe_i=2.5).meta["probe_i"] == 2.5
    assert pvtol.simulate(X0, 1.0, probe_o=1.5).meta["probe_o"] == 1.5
    assert pvtol.simulate(X0, 1.0, integration=_ProbedIntegration(probe_i=3.0)).meta["probe_i"] == 3.0
    with pytest.raises(PvtolInputError, match=r"unknown argument\(s\) probe_x; valid: .*probe_i.*probe_o"):
        pvtol.simulate(X0, 1.0, probe_x=1.0)  # the valid keywords listed are the groups' fields, new ones too


def test_a_new_field_reaches_the_analyses(probed):
    from pvtol.analysis import compare, lyapunov, reproduce, roa, sweep, theorem

    rep = reproduce.reproduce((0.0,), 1.0, 0.5, probe_i=2.0)
    assert rep.batch.meta["probe_i"] == 2.0
    plan = roa.plan_map(("theta", "theta_dot"), [(-1, 1), (-1, 1)], 2, probe_o=4.0)
    assert plan.settings["probe_o"] == 4.0 and plan.jobs[0]["probe_o"] == 4.0
    assert "probe_o" not in roa.plan_map(("theta", "theta_dot"), [(-1, 1), (-1, 1)], 2).settings  # unchanged
    setup = sweep.with_options(sweep.Setup(), "sweep", {}, {"probe_i": 1.0})
    assert setup.simulate_kwargs("paper", converge_tol=1e-3, settle_tol=1e-2)["probe_i"] == 1.0
    assert setup.to_dict()["options"] == {"probe_i": 1.0} and "options" not in sweep.Setup().to_dict()
    # theorem, lyapunov and compare hand them to every simulate (the same helper, checked here without a run)
    for func, fixed in (("run_theorem", theorem.FIXED), ("run_lyapunov", lyapunov.FIXED), ("compare", compare.FIXED)):
        _, given = O.analysis_options(func, {}, {"probe_i": 1.0, "probe_o": 2.0}, defaults={}, fixed=fixed)
        assert given == {"probe_i": 1.0, "probe_o": 2.0}


def test_every_analysis_hands_a_new_field_to_each_of_its_simulations(probed, monkeypatch):
    """End to end: each simulation a theorem, Lyapunov or compare run makes (chunks, re-check,
    example) has the field given to the analysis as a flat keyword."""
    from pvtol.analysis import compare, lyapunov, runner, theorem

    seen = []
    real = pvtol.simulate

    def recording(*args, **kwargs):
        res = real(*args, **kwargs)
        seen.append(res.meta.get("probe_i"))
        return res

    for module in (theorem, lyapunov, runner):
        monkeypatch.setattr(module, "simulate", recording)
    theorem.run_theorem(2, t_final=0.5, n_check=0, progress=False, probe_i=1.0)  # chunks and the re-check
    lyapunov.run_lyapunov(1, t_final=0.5, dt_out=0.1, progress=False, probe_i=2.0)
    compare.compare(
        ["paper"],
        cases=["nominal"],
        n_sample=1,
        roa_resolution=1,
        progress=False,
        integration=_ProbedIntegration(probe_i=3.0),
    )
    assert len(seen) >= 6 and set(seen) == {1.0, 2.0, 3.0}, seen
    with pytest.raises(PvtolInputError, match=r"run_theorem\(\) sets eps itself"):
        theorem.run_theorem(2, t_final=0.5, plant=Plant(eps=0.1))


def test_a_new_field_is_a_flag_of_every_command_that_takes_its_group(probed, tmp_path, capsys):
    import importlib

    from pvtol.cli import _common
    from pvtol.cli.main import COMMANDS, build_parser, main

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    seen = 0
    for command in COMMANDS:
        groups = getattr(
            importlib.import_module(f"pvtol.cli.{command}"),
            "GROUPS",
            _common.ALL_GROUPS if command == "simulate" else (),
        )
        flags = {o for a in sub.choices[command]._actions for o in a.option_strings}
        for group, flag in (("integration", "--probe-i"), ("outcomes", "--probe-o")):
            assert (flag in flags) == (group in groups), (command, flag)
            seen += group in groups
    assert seen >= 8  # simulate (both), theorem (both), roa (both), lyapunov, sweep, compare, reproduce
    out = tmp_path / "run.npz"
    assert (
        main(
            [
                "simulate",
                "--x0",
                "2,4,pi/3,3,1,1",
                "--t-final",
                "1",
                "--probe-i",
                "0.5",
                "--probe-o",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    capsys.readouterr()
    meta = pvtol.SimulationResult.load(out).meta
    assert meta["probe_i"] == 0.5 and meta["probe_o"] == 2.0


def test_every_command_that_simulates_declares_its_groups_and_passes_them_on():
    """Each command's group flags are those of its groups' fields, and simulation_options reads
    them back as the analysis's flat keywords (None left out: the analysis's default applies)."""
    from pvtol.cli import _common
    from pvtol.cli.main import build_parser

    parser = build_parser()
    args = parser.parse_args(["theorem", "--method", "dopri5", "--exact-outputs", "--settle-tol", "0.05"])
    got = _common.simulation_options(args, ("integration", "outcomes"))
    assert got["method"] == "dopri5" and got["interpolate"] is False and got["settle_tol"] == 0.05
    assert "dt" not in got and got["diverge_bound"] == 1e12  # the theorem's own default
    args = parser.parse_args(["roa", "--axes", "theta,theta_dot", "--ranges=-1:1,-1:1", "--drag", "0.1"])
    got = _common.simulation_options(args, ("plant", "integration", "outcomes"))
    assert got["drag"] == 0.1 and got["max_steps"] == 50_000 and "interpolate" not in got


def test_groups_pickle_and_copy_with_their_checked_values():
    """A group travels to a Dask worker or a copy whole: the same fields, the same checked values."""
    import copy
    import pickle

    for group in (
        Plant(eps=[0.1, 0.2]),
        Integration(method="rk4"),
        Sampling(hold=0.01, noise=0.1),
        Limits(u_min=(0, -1)),
        Outcomes(t_eval=[0, 1]),
    ):
        for other in (pickle.loads(pickle.dumps(group)), copy.deepcopy(group)):
            assert other == group and other.to_dict() == group.to_dict()
