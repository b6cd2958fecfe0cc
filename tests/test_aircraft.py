"""Physical units: pvtol.Aircraft's map to eq. (1), drag, the thrust-dependent limit, to_si, the CLI.

The map is checked three ways: symbolically (sympy rescales python-control's SI equations and
reads ε, the drag and the inputs off the result), against an independent SI implementation of
python-control's ``examples/pvtol.py`` equations written here (integrated by scipy and compared
with pvtol.simulate + to_si), and by round trips.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from conftest import PAPER_X0

import pvtol
from pvtol import Aircraft, PvtolInputError, SimulationResult, _trig
from pvtol.cli.main import main
from pvtol.controllers.paper import paper_terms
from pvtol.model import Params, linearize, vector_field

DUCTED_FAN = dict(m=4.0, J=0.0475, r=0.25, g=9.8, c=0.05)  # python-control examples/pvtol.py


# ---------------------------------------------------------------- an independent SI model


def si_field(m, J, r, g, c):
    """python-control's PVTOL (examples/pvtol.py, _pvtol_update), without its clipping: state
    (X, Y, θ, Ẋ, Ẏ, θ̇) in SI, inputs (F1 lateral, F2 thrust) in N."""

    def f(S, F1, F2):
        th = S[2]
        return np.array(
            [
                S[3],
                S[4],
                S[5],
                (F1 * np.cos(th) - F2 * np.sin(th) - c * S[3]) / m,
                (F1 * np.sin(th) + F2 * np.cos(th) - m * g - c * S[4]) / m,
                r * F1 / J,
            ]
        )

    return f


def si_closed_loop(m, J, r, g, c, L, *, clip_ratio=None, thrust_max=None):
    """The paper's law (default gains, in normalized units) flying the SI plant, scaled here by
    hand: s = (X/L, Y/L, θ, Ẋ T/L, Ẏ T/L, θ̇ T) with T = √(L/g); F2 = m g u1, F1 = J u2 / (r T²).
    clip_ratio, thrust_max: python-control's clipping, F2 in [0, thrust_max], |F1| <= ρ F2."""
    T = math.sqrt(L / g)
    f = si_field(m, J, r, g, c)
    p = tuple(float(v) for v in pvtol.PaperController().params_array())

    def rhs(t, S):
        s = (S[0] / L, S[1] / L, S[2], S[3] * T / L, S[4] * T / L, S[5] * T)
        u1, u2 = paper_terms(*s, *p)[:2]
        F2, F1 = m * g * u1, J * u2 / (r * T * T)
        if thrust_max is not None:
            F2 = min(max(F2, 0.0), thrust_max)
        if clip_ratio is not None:
            F1 = min(max(F1, -clip_ratio * F2), clip_ratio * F2)
        return f(S, F1, F2)

    return rhs


def _reference(rhs, S0, t_si):
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        rhs, (0.0, float(t_si[-1])), np.asarray(S0, float), method="DOP853", t_eval=t_si, rtol=1e-12, atol=1e-12
    )
    assert sol.success, sol.message
    return sol.y.T


def _rel_error(a, b):
    """Largest |a - b| per state, relative to that state's largest magnitude in b."""
    return np.max(np.abs(a - b) / np.maximum(np.max(np.abs(b), axis=0), 1e-300))


@pytest.mark.parametrize("L", [1.0, 0.3])
def test_simulate_and_to_si_match_an_independent_si_model_with_drag_and_eps(L):
    ac = Aircraft(**DUCTED_FAN, length_unit=L)
    assert ac.eps > 0.04 and ac.drag > 0  # ε ≠ 0 and drag: both terms are exercised
    S0 = np.array([0.6, 1.2, 0.4, 0.5, -0.3, 0.2]) * [L, L, 1, 1, 1, 1]  # SI
    t_si = np.linspace(0.0, 8.0, 81)
    ref = _reference(si_closed_loop(**DUCTED_FAN, L=L), S0, t_si)
    res = pvtol.simulate(
        ac.state_from_si(S0),
        ac.time_from_si(t_si[-1]),
        **ac.plant_kwargs(),
        t_eval=ac.time_from_si(t_si),
        rtol=1e-12,
        atol=1e-13,
    )
    si = res.to_si(ac)
    assert si.t == pytest.approx(t_si, rel=1e-14)
    assert _rel_error(si.states, ref) <= 1e-6
    # the inputs: the law evaluated on the reference's states, converted by hand
    T = math.sqrt(L / 9.8)
    u = pvtol.PaperController()(ac.state_from_si(ref))
    assert np.allclose(si.inputs[:, 0], 4.0 * 9.8 * u[:, 0], rtol=1e-5, atol=1e-6 * 40)
    assert np.allclose(si.lateral_force, 0.0475 * u[:, 1] / (0.25 * T * T), rtol=1e-5, atol=1e-6)
    assert np.allclose(si.inputs[:, 1], 0.25 * si.lateral_force, rtol=1e-14)  # moment = r F1


def test_the_thrust_limits_match_python_controls_clipping():
    """python-control clips F2 to [0, 1.5 m g] and F1 to ±0.1 F2: pvtol's u_min/u_max and
    u2_per_u1 = Aircraft.u2_per_u1(0.1) are the same limits, applied by the simulator."""
    ac = Aircraft(**DUCTED_FAN)
    S0 = np.array([1.0, 2.0, 0.3, 0.0, 0.0, 0.0])
    t_si = np.linspace(0.0, 6.0, 61)
    ref = _reference(si_closed_loop(**DUCTED_FAN, L=1.0, clip_ratio=0.1, thrust_max=1.5 * 4 * 9.8), S0, t_si)
    res = pvtol.simulate(
        ac.state_from_si(S0),
        ac.time_from_si(t_si[-1]),
        **ac.plant_kwargs(),
        t_eval=ac.time_from_si(t_si),
        rtol=1e-12,
        atol=1e-13,
        u_min=(0.0, -np.inf),
        u_max=(1.5, np.inf),
        u2_per_u1=ac.u2_per_u1(0.1),
    )
    si = res.to_si(ac)
    assert _rel_error(si.states, ref) <= 1e-6
    assert np.all(np.abs(si.lateral_force) <= 0.1 * si.inputs[:, 0] * (1 + 1e-12))
    assert np.any(si.inputs[:, 0] == 0.0)  # the thrust limit binds at the start (the law asks for u1 < 0)


# ---------------------------------------------------------------- the map itself


def test_the_scaling_symbolically():
    """Rescale python-control's SI equations with X = L x(t/T), T = √(L/g), F2 = m g u1,
    F1 = J u2/(r T²): the result is eq. (1) with gravity 1, ε = J/(m r L), drag = c T/m."""
    import sympy as sp

    m, J, r, g, c, L = sp.symbols("m J r g c L", positive=True)
    th, u1, u2, xp, yp = sp.symbols("theta u1 u2 xp yp", real=True)  # xp = dx/dτ
    T = sp.sqrt(L / g)
    F2, F1 = m * g * u1, J * u2 / (r * T**2)
    Xd, Yd = L / T * xp, L / T * yp  # dX/dt = (L/T) dx/dτ
    Xdd = (F1 * sp.cos(th) - F2 * sp.sin(th) - c * Xd) / m
    Ydd = (F1 * sp.sin(th) + F2 * sp.cos(th) - m * g - c * Yd) / m
    thdd = r * F1 / J
    xpp, ypp, thpp = (sp.simplify(e * T**2 / L) for e in (Xdd, Ydd)), None, sp.simplify(thdd * T**2)
    xpp, ypp = list(xpp)
    eps, drag = sp.symbols("epsilon d")
    eps_of, drag_of = J / (m * r * L), c * T / m
    eq1_x = -sp.sin(th) * u1 + eps * sp.cos(th) * u2 - drag * xp
    eq1_y = sp.cos(th) * u1 + eps * sp.sin(th) * u2 - 1 - drag * yp
    assert sp.simplify(xpp - eq1_x.subs({eps: eps_of, drag: drag_of})) == 0
    assert sp.simplify(ypp - eq1_y.subs({eps: eps_of, drag: drag_of})) == 0
    assert sp.simplify(thpp - u2) == 0
    # the package's numbers are these expressions
    for fig in (DUCTED_FAN, dict(m=0.7, J=0.003, r=0.08, g=9.81, c=0.2)):
        for length in (1.0, 0.25):
            ac = Aircraft(**fig, length_unit=length)
            values = {m: fig["m"], J: fig["J"], r: fig["r"], g: fig["g"], c: fig["c"], L: length}
            assert ac.eps == pytest.approx(float(eps_of.subs(values)), rel=1e-15)
            assert ac.drag == pytest.approx(float(drag_of.subs(values)), rel=1e-15)
            assert ac.time_unit == pytest.approx(float(T.subs(values)), rel=1e-15)


def test_vector_field_is_the_si_field_scaled():
    """At random states and inputs, pvtol's normalized field (with ε and drag from the aircraft)
    is python-control's SI field divided by the scales."""
    rng = np.random.default_rng(3)
    ac = Aircraft(**DUCTED_FAN, length_unit=0.5)
    f = si_field(**DUCTED_FAN)
    L, T = 0.5, math.sqrt(0.5 / 9.8)
    for _ in range(20):
        S = rng.uniform(-2, 2, 6)
        F1, F2 = rng.uniform(-5, 5), rng.uniform(0, 80)
        s, u = ac.state_from_si(S), ac.inputs_from_forces([F1, F2])
        dS = f(S, F1, F2)
        ds = vector_field(s, u, ac.params())
        # d/dτ of the normalized state = T × (d/dt of the SI state) / (the state's scale)
        scale = np.array([L, L, 1, L / T, L / T, 1 / T])
        assert np.allclose(ds, T * dS / scale, rtol=1e-12, atol=1e-12)


def test_round_trips_and_scales():
    ac = Aircraft(**DUCTED_FAN, length_unit=0.7)
    rng = np.random.default_rng(0)
    s = rng.normal(size=(4, 3, 6))
    u = rng.normal(size=(5, 2))
    assert np.allclose(ac.state_from_si(ac.state_to_si(s)), s, rtol=1e-15)
    assert np.allclose(ac.state_to_si(ac.state_from_si(s)), s, rtol=1e-15)
    assert np.allclose(ac.inputs_from_si(ac.inputs_to_si(u)), u, rtol=1e-15)
    assert np.allclose(ac.inputs_from_forces(ac.forces(u)), u, rtol=1e-15)
    assert ac.time_from_si(ac.time_to_si(2.5)) == pytest.approx(2.5, rel=1e-15)
    T = math.sqrt(0.7 / 9.8)
    assert ac.time_unit == pytest.approx(T) and ac.velocity_unit == pytest.approx(0.7 / T)
    # what each input is: u1 = 1 is the weight, u2 = 1 is θ̈ = 1/T² [rad/s²]
    assert np.allclose(ac.inputs_to_si([1.0, 0.0]), [4 * 9.8, 0.0])
    assert np.allclose(ac.inputs_to_si([0.0, 1.0]), [0.0, 0.0475 / T**2])  # rolling moment J θ̈
    assert np.allclose(ac.forces([0.0, 1.0]), [0.0475 / (0.25 * T**2), 0.0])  # (F1, F2) order
    assert np.allclose(ac.forces([2.0, 0.0]), [0.0, 2 * 4 * 9.8])
    # hover is hover in both: u1 = 1 holds the weight, and the normalized model's hover input is (1, 0)
    assert np.allclose(ac.inputs_from_si([4 * 9.8, 0.0]), ac.params().hover_input)
    assert ac.params() == Params(eps=0.0475 / 0.7, gravity=1.0, drag=0.05 * T / 4)


def test_with_eps_and_the_thrust_ratio():
    ac = Aircraft(**DUCTED_FAN)
    assert ac.eps == pytest.approx(0.0475) and ac.length_unit == 1.0  # the default length unit: 1 m
    a3 = ac.with_eps(0.3)
    assert a3.eps == pytest.approx(0.3, rel=1e-15) and a3.length_unit == pytest.approx(0.0475 / 0.3)
    # |F1| <= ρ F2 is |u2| <= (ρ/ε) u1, checked on the forces of the bound itself
    k = ac.u2_per_u1(0.1)
    assert k == pytest.approx(0.1 / ac.eps)
    F1, F2 = ac.forces([3.0, k * 3.0])
    assert pytest.approx(0.1 * F2, rel=1e-14) == F1


def test_presets():
    presets = pvtol.aircraft_presets()
    assert set(presets) >= {"ducted-fan"} and len(presets) >= 3
    fan = presets["ducted-fan"]
    assert fan == Aircraft(**DUCTED_FAN) and fan.name == "ducted-fan"
    assert fan.eps == pytest.approx(0.0475) and fan.time_unit == pytest.approx(math.sqrt(1 / 9.8))
    assert fan.drag == pytest.approx(0.05 * math.sqrt(1 / 9.8) / 4)
    quad = presets["quadrotor-plane"]
    assert quad.r == math.inf and quad.eps == 0.0 and np.all(quad.forces([1.0, 2.0])[..., 0] == 0)
    for name, ac in presets.items():
        assert Aircraft.from_spec(name) == ac and Aircraft.from_dict(json.loads(json.dumps(ac.to_dict()))) == ac
        assert pvtol.model.aircraft.PRESETS[name]["source"]


def test_from_spec():
    assert Aircraft.from_spec("m=4,J=0.0475,r=0.25") == Aircraft(m=4, J=0.0475, r=0.25)
    assert Aircraft.from_spec(" m = 4 , J=0.0475,r=0.25,g=9.8,c=0.05,L=0.5") == Aircraft(**DUCTED_FAN, length_unit=0.5)
    assert Aircraft.from_spec("m=1,J=1,r=inf").eps == 0.0
    # numbers as the command line reads them (--x0 pi/3): multiples of pi too
    assert Aircraft.from_spec("m=pi,J=pi/4,r=0.25") == Aircraft(m=math.pi, J=math.pi / 4, r=0.25)


@pytest.mark.parametrize(
    "spec, needle",
    [
        ("m=4,J=0.0475", "lacks r"),
        ("J=1,r=1", "lacks m"),
        ("m=4,J=1,r=1,q=2", "unknown key 'q'"),
        ("m=4,J=x,r=1", "J = 'x' is not a number"),
        ("m=٤,J=1,r=1", "m = '٤' is not a number"),
        ("m=4,J=1,r=1e٣", "r = '1e٣' is not a number"),
        ("m=-4,J=1,r=1", "m (mass [kg]) must be > 0"),
        ("m=4,J=1,r=1,m=5", "m given twice"),
        ("m=4,J=1,r=0", "r (the lever arm"),
        ("m=4,J=1,r=nan", "got nan"),
        ("m=4,J=1,r=1,c=-1", "c must be >= 0"),
        ("m=4,J=1,r=1,g=0", "g (gravity"),
        ("m=4,J=1,r=1,L=0", "length_unit"),
        ("m=4,J=inf,r=1", "J must be finite"),
        ("bogus", "unknown aircraft 'bogus'"),
        ("m=4,,J=1", "is not KEY=VALUE"),
        ("", "unknown aircraft"),
        ("m=1e-300,J=1e300,r=1e-300", "beyond the float range"),
    ],
)
def test_bad_specs_name_what_is_wrong(spec, needle):
    with pytest.raises(PvtolInputError, match=None) as exc:
        Aircraft.from_spec(spec)
    assert needle in str(exc.value)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(m=0, J=1, r=1), "m (mass"),
        (dict(m=1, J=-1, r=1), "J (moment"),
        (dict(m=1, J=1, r=-1), "r (the lever"),
        (dict(m=float("nan"), J=1, r=1), "m must be finite"),
        (dict(m="4", J=1, r=1), "m must be a number"),
        (dict(m=1, J=1, r=1, c=-0.1), "c must be >= 0"),
        (dict(m=1, J=1, r=1, g=-9.8), "g (gravity"),
        (dict(m=1, J=1, r=1, length_unit=0), "length_unit (length unit"),
        (dict(m=1, J=1, r=1, name=3), "name"),
    ],
)
def test_bad_aircraft_name_the_argument(kwargs, needle):
    with pytest.raises(PvtolInputError) as exc:
        Aircraft(**kwargs)
    assert needle in str(exc.value)


def test_other_refusals():
    quad = Aircraft.preset("quadrotor-plane")
    with pytest.raises(PvtolInputError, match="no lateral force"):
        quad.u2_per_u1(0.1)
    with pytest.raises(PvtolInputError, match="no lateral force"):
        quad.with_eps(0.1)
    with pytest.raises(PvtolInputError, match="F1 must be 0"):
        quad.inputs_from_forces([1.0, 1.0])
    with pytest.raises(PvtolInputError, match="lateral_per_thrust must be >= 0"):
        Aircraft(**DUCTED_FAN).u2_per_u1(-0.1)
    with pytest.raises(PvtolInputError, match="unknown aircraft preset"):
        Aircraft.preset("harrier")
    with pytest.raises(PvtolInputError, match="state_si must have a last axis of length 6"):
        Aircraft(**DUCTED_FAN).state_from_si([1, 2, 3])
    with pytest.raises(PvtolInputError, match="state must be finite"):
        Aircraft(**DUCTED_FAN).state_to_si([np.nan, 0, 0, 0, 0, 0])


# ---------------------------------------------------------------- drag in the model and the simulator


def test_drag_zero_leaves_results_bit_for_bit_unchanged():
    """Every option the simulator has, run without the new arguments and with drag = 0 and no
    thrust-dependent limit: equal to the last bit (states, inputs, metrics, counts)."""
    batch = np.array([PAPER_X0, [0.5, -1.0, 0.3, 0.0, 0.2, -0.1], [1.0, 1.0, -0.2, 0.1, 0.0, 0.0]])
    setups = [
        dict(x0=PAPER_X0, t_final=20.0, eps=0.3),
        dict(x0=batch, t_final=10.0, eps=[0.0, 0.1, 0.3], gravity=[1.0, 1.2, 0.9]),
        dict(x0=PAPER_X0, t_final=10.0, u_min=(0.0, -5.0), u_max=(8.0, 5.0), converge_tol=1e-3),
        dict(x0=PAPER_X0, t_final=5.0, hold=0.02, delay=0.01, noise=0.001),
        dict(x0=batch, t_final=3.0, method="rk4", dt=0.01),
    ]
    for setup in setups:
        a = pvtol.simulate(**setup)
        n = np.atleast_2d(setup["x0"]).shape[0]
        for extra in (dict(drag=0.0, u2_per_u1=None), dict(drag=np.zeros(n))):
            b = pvtol.simulate(**setup, **extra)
            for name in ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times"):
                assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), (setup, name)
            assert np.all(b.plant[:, 2] == 0.0) and b.meta["plant"]["drag"] in (0.0, [0.0] * n)


def test_the_field_with_drag_zero_is_eq_1_exactly_and_drag_damps_velocities():
    rng = np.random.default_rng(5)
    s, u = rng.normal(size=(50, 6)), rng.normal(size=(50, 2))
    th = s[:, 2]
    sin, cos = _trig.sin(th), _trig.cos(th)  # the field's sin and cos (within 1 ulp of libm's)
    eq1 = np.stack(
        [
            s[:, 3],
            s[:, 4],
            s[:, 5],
            -sin * u[:, 0] + 0.2 * cos * u[:, 1],
            cos * u[:, 0] + 0.2 * sin * u[:, 1] - 1.0,
            u[:, 1],
        ],
        axis=-1,
    )
    assert np.array_equal(vector_field(s, u, Params(eps=0.2)), eq1)
    assert np.array_equal(vector_field(s, u, Params(eps=0.2, drag=0.0)), eq1)
    with_drag = vector_field(s, u, Params(eps=0.2, drag=0.3))
    assert np.allclose(
        with_drag - eq1, np.column_stack([np.zeros((50, 3)), -0.3 * s[:, 3], -0.3 * s[:, 4], np.zeros(50)]), atol=1e-15
    )
    assert Params(drag=0.3).as_array().tolist() == [0.0, 1.0, 0.3]
    assert Params().to_dict() == {"eps": 0.0, "gravity": 1.0} and Params(drag=0.3).to_dict()["drag"] == 0.3
    with pytest.raises(PvtolInputError, match="drag must be >= 0"):
        Params(drag=-0.1)


def test_linearize_with_drag_matches_finite_differences():
    p = Params(eps=0.1, drag=0.25)
    s0 = np.array([0.3, -0.2, 0.4, 0.5, -0.6, 0.2])
    u0 = np.array([1.3, -0.4])
    A, B = linearize(p, s0, u0)
    h = 1e-6
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        assert np.allclose((vector_field(s0 + e, u0, p) - vector_field(s0 - e, u0, p)) / (2 * h), A[:, k], atol=1e-8)
    assert A[3, 3] == A[4, 4] == -0.25
    assert linearize(Params())[0][3, 3] == 0.0


def test_a_batch_with_drag_per_trajectory_equals_each_alone():
    batch = pvtol.simulate([PAPER_X0] * 2, 10.0, eps=0.1, drag=[0.0, 0.2])
    alone = pvtol.simulate(PAPER_X0, 10.0, eps=0.1, drag=0.2)
    assert np.array_equal(batch.trajectory(1).states, alone.states, equal_nan=True)
    assert np.array_equal(batch.trajectory(0).states, pvtol.simulate(PAPER_X0, 10.0, eps=0.1).states)
    assert not np.allclose(batch.states[0], batch.states[1])  # drag changes the trajectory
    assert batch.drag.tolist() == [0.0, 0.2] and batch.trajectory(1).meta["plant"]["drag"] == 0.2


def test_save_and_load_carry_drag(tmp_path):
    res = pvtol.simulate([PAPER_X0] * 2, 2.0, eps=[0.0, 0.1], drag=[0.0, 0.05], u2_per_u1=5.0)
    path = res.save(tmp_path / "r.npz")
    back = SimulationResult.load(path)
    assert back.drag.tolist() == [0.0, 0.05] and back.meta["plant"]["drag"] == [0.0, 0.05]
    assert back.meta["u2_per_u1"] == 5.0


def test_a_file_written_before_drag_loads_with_drag_zero(tmp_path):
    res = pvtol.simulate(PAPER_X0, 1.0, eps=0.2)
    arrays = {
        k: getattr(res, k) for k in ("t", "states_all", "inputs_all", "metrics", "counts", "status_codes", "end_times")
    }
    meta = {**res.meta, "single": True, "plant": {"eps": 0.2, "gravity": 1.0}}  # the old layout
    path = tmp_path / "old.npz"
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), plant=res.plant[:, :2], **arrays)
    back = SimulationResult.load(path)
    assert back.plant.shape == (1, 3) and back.drag == 0.0 and back.eps == 0.2
    assert np.array_equal(back.states, res.states)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(drag=-0.1), "drag must be >= 0"),
        (dict(drag=np.nan), "drag must be finite"),
        (dict(drag="0.1"), "drag must be"),
        (dict(drag=[0.1, 0.2, 0.3], x0=[PAPER_X0] * 2), "and drag 3: give each"),
        (dict(u2_per_u1=-1.0), "u2_per_u1 must be >= 0"),
        (dict(u2_per_u1=np.inf), "u2_per_u1 must be finite"),
        (dict(u2_per_u1="1"), "u2_per_u1 must be a number"),
    ],
)
def test_simulate_refuses_bad_drag_and_ratio(kwargs, needle):
    args = {"x0": PAPER_X0, "t_final": 1.0, **kwargs}
    with pytest.raises(PvtolInputError) as exc:
        pvtol.simulate(**args)
    assert needle in str(exc.value)


# ---------------------------------------------------------------- the thrust-dependent limit


def test_the_ratio_limit_binds_and_is_respected():
    k = 0.5
    t = np.linspace(0, 20, 2001)
    free = pvtol.simulate(PAPER_X0, 20.0, t_eval=t)
    lim = pvtol.simulate(PAPER_X0, 20.0, t_eval=t, u2_per_u1=k)
    u1, u2 = lim.inputs[:, 0], lim.inputs[:, 1]
    ok = ~np.isnan(u1)
    assert np.all(np.abs(u2[ok]) <= k * np.maximum(u1[ok], 0.0))
    assert np.all(u2[ok][u1[ok] <= 0] == 0.0)  # no thrust, no rolling moment
    # it binds: the law asked for more than the limit gives
    asked = pvtol.PaperController()(lim.states[ok])
    assert np.any(np.abs(asked[:, 1]) > k * np.maximum(u1[ok], 0.0) + 1e-3)
    # and it changes the outcome: the paper's example converges without it and fails with it
    assert free.status_names == "finished" and lim.status_names != "finished"


def test_the_ratio_limit_under_sample_and_hold_and_with_box_limits():
    k, x0 = 0.5, [2.0, -2.0, 0.5, 1.0, 0.0, 0.5]
    t = np.linspace(0, 20, 2001)
    free = pvtol.simulate(x0, 20.0, hold=0.01, t_eval=t)
    res = pvtol.simulate(x0, 20.0, hold=0.01, u_min=(0.0, -np.inf), u_max=(20.0, np.inf), u2_per_u1=k, t_eval=t)
    assert np.nanmax(np.abs(free.inputs[:, 1]) / free.inputs[:, 0]) > k  # without it, the ratio exceeds k
    u = res.inputs[~np.isnan(res.inputs[:, 0])]
    assert np.all(u[:, 0] >= 0) and np.all(np.abs(u[:, 1]) <= k * u[:, 0])
    assert np.any(np.abs(u[:, 1]) == k * u[:, 0]) and np.any(u[:, 1] != 0)  # it binds, and is not all zero
    assert res.peak_u2 <= k * res.peak_u1 and res.status_names == "finished"


def test_a_ratio_limit_that_never_binds_changes_nothing():
    """Where u1 stays > 0 and |u2|/u1 below k, the limit leaves the trajectory bit for bit alone."""
    x0 = [2.0, -2.0, 0.5, 1.0, 0.0, 0.5]
    free = pvtol.simulate(x0, 20.0, hold=0.01)
    assert free.min_u1 > 0.7 and free.peak_u2 / free.min_u1 < 5
    wide = pvtol.simulate(x0, 20.0, hold=0.01, u_min=(0.0, -np.inf), u2_per_u1=5.0)
    assert np.array_equal(wide.states, free.states) and np.array_equal(wide.inputs, free.inputs)


# ---------------------------------------------------------------- to_si


def test_to_si_refuses_a_result_of_another_plant():
    ac = Aircraft(**DUCTED_FAN)
    res = pvtol.simulate(PAPER_X0, 1.0, eps=0.3)
    with pytest.raises(PvtolInputError, match=r"aircraft: trajectory 0 was simulated with eps 0.3"):
        res.to_si(ac)
    with pytest.raises(PvtolInputError, match="records no aircraft"):
        res.to_si()
    with pytest.raises(PvtolInputError, match=r"aircraft must be pvtol.Aircraft"):
        res.to_si({"m": 4})


def test_to_si_of_a_batch_and_its_files(tmp_path):
    ac = Aircraft.preset("ducted-fan")
    X0 = ac.state_from_si([[1.0, 2.0, 0.3, 0, 0, 0], [-1.0, 0.5, -0.2, 0.1, 0, 0]])
    res = pvtol.simulate(X0, ac.time_from_si(3.0), **ac.plant_kwargs(), t_eval=ac.time_from_si(np.linspace(0, 3, 31)))
    si = res.to_si(ac)
    assert si.states.shape == (2, 31, 6) and si.inputs.shape == (2, 31, 2) and si.lateral_force.shape == (2, 31)
    assert np.allclose(si.states[:, 0], [[1.0, 2.0, 0.3, 0, 0, 0], [-1.0, 0.5, -0.2, 0.1, 0, 0]])
    assert si.t[-1] == pytest.approx(3.0) and np.allclose(si.t_end, 3.0)
    with open(si.to_csv(tmp_path / "b.csv")) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [
        "trajectory",
        "t [s]",
        "x [m]",
        "y [m]",
        "theta [rad]",
        "x_dot [m/s]",
        "y_dot [m/s]",
        "theta_dot [rad/s]",
        "thrust [N]",
        "moment [N m]",
        "F1 [N]",
    ]
    table = np.array(rows[1:], dtype=float)
    assert np.allclose(table[31:, 2:8], si.states[1], rtol=1e-9) and np.allclose(table[:31, 8], si.inputs[0, :, 0])
    back = SimulationResult.load(si.save(tmp_path / "b.npz"))
    assert np.array_equal(back.states, res.states) and back.to_si().aircraft == ac
    with np.load(tmp_path / "b.npz") as data:
        assert np.array_equal(data["si_states"], si.states)
        assert json.loads(str(data["meta"]))["si_units"]["si_states"] == ["m", "m", "rad", "m/s", "m/s", "rad/s"]
    assert "ducted-fan" in si.summary() and " N m" in si.summary()


# ---------------------------------------------------------------- the command line


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_simulate_with_an_aircraft_writes_si(capsys, tmp_path):
    spec = "m=4,J=0.0475,r=0.25,g=9.8,c=0.05"
    out = tmp_path / "a.csv"
    code, stdout, err = _run(
        capsys,
        "simulate",
        "--aircraft",
        spec,
        "--x0",
        "1,2,0.3,0,0,0",
        "--t-final",
        "3",
        "--dt-out",
        "0.1",
        "--out",
        str(out),
    )
    assert code == 0 and err == "" and "ended at 3 s" in stdout and "peak thrust" in stdout
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["t [s]", "x [m]", "y [m]"] and len(rows) == 32
    table = np.array(rows[1:], dtype=float)
    ac = Aircraft(**DUCTED_FAN)
    ref = pvtol.simulate(
        ac.state_from_si([1, 2, 0.3, 0, 0, 0]),
        ac.time_from_si(3.0),
        **ac.plant_kwargs(),
        controller=pvtol.controllers.make("paper"),
        t_eval=ac.time_from_si(np.linspace(0, 3, 31)),
    ).to_si(ac)
    assert np.allclose(table[:, 0], ref.t) and np.allclose(table[:, 1:7], ref.states, rtol=1e-8, atol=1e-12)
    # a preset, the NPZ, and the lateral-force limit in SI
    npz = tmp_path / "a.npz"
    code, stdout, err = _run(
        capsys,
        "simulate",
        "--aircraft",
        "ducted-fan",
        "--x0",
        "1,2,0.3,0,0,0",
        "--t-final",
        "3",
        "--lateral-per-thrust",
        "0.1",
        "--out",
        str(npz),
    )
    assert code == 0 and err == ""
    si = SimulationResult.load(npz).to_si()
    assert si.aircraft == ac and si.aircraft.name == "ducted-fan"
    assert np.all(np.abs(si.lateral_force) <= 0.1 * np.maximum(si.inputs[..., 0], 0) * (1 + 1e-12))
    assert np.any(si.inputs[..., 0] < 0) and np.all(si.lateral_force[si.inputs[..., 0] <= 0] == 0)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--aircraft", "m=4,J=0.0475"], "--aircraft: aircraft spec 'm=4,J=0.0475' lacks r"),
        (["--aircraft", "m=4,J=0.0475,r=0.25,k=1"], "--aircraft: aircraft spec: unknown key 'k'"),
        (["--aircraft", "m=4,J=abc,r=0.25"], "--aircraft: aircraft spec: J = 'abc' is not a number"),
        (["--aircraft", "m=-4,J=0.0475,r=0.25"], "--aircraft: m (mass [kg]) must be > 0"),
        (["--aircraft", "harrier"], "--aircraft: unknown aircraft 'harrier'"),
        (["--aircraft", "ducted-fan", "--eps", "0.1"], "--eps: the plant's eps comes from --aircraft"),
        (["--lateral-per-thrust", "0.1"], "--lateral-per-thrust: is a limit in SI forces and needs --aircraft"),
        (
            ["--aircraft", "quadrotor-plane", "--lateral-per-thrust", "0.1"],
            "--lateral-per-thrust: this aircraft has no",
        ),
        (["--aircraft", "ducted-fan", "--lateral-per-thrust", "0.1", "--u2-per-u1", "2"], "give one of them"),
        (["--u2-per-u1", "-1"], "--u2-per-u1: must be >= 0"),
        (["--aircraft", "ducted-fan", "--x0", "0,0,1.6,0,0,0"], "--x0: "),
    ],
)
def test_cli_bad_aircraft_options_exit_2_with_one_line(capsys, argv, needle):
    base = ["simulate", "--x0", "0,0,0,0,0,0", "--t-final", "1"]
    if "--x0" in argv:
        base = ["simulate", "--t-final", "1"]
    code, out, err = _run(capsys, *base, *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("pvtol simulate: error: ") and needle in err, err


def test_cli_u2_per_u1_changes_the_outcome(capsys):
    code, out, _ = _run(capsys, "simulate", "--x0", "2,4,1.0471975511965976,3,1,1", "--u2-per-u1", "0.5")
    assert code == 0 and not out.startswith("finished")
    code, out, _ = _run(capsys, "simulate", "--x0", "2,4,1.0471975511965976,3,1,1")
    assert code == 0 and out.startswith("finished; ")
