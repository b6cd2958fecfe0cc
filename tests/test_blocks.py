"""Sample-and-hold, input delay and measurement noise: the simulator's blocks, stated exactly."""

import numpy as np
import pytest

import pvtol
from pvtol import PAPER_X0, PvtolInputError

HOVER = np.zeros(6)


def _ramp(t, s):
    """A law that reads only the time: its applied value tells when it was sampled."""
    return 1.0 + t, 0.0


@pytest.mark.parametrize("hold, delay", [(0.1, 0.0), (0.1, 0.25), (0.05, 0.1), (0.2, 0.05)])
def test_hold_and_delay_apply_the_sample_taken_at_floor_t_minus_delay(hold, delay):
    t = np.linspace(0.0, 1.0, 101)[:-1] + 0.003  # off the sampling and arrival instants
    res = pvtol.simulate(HOVER, 1.0, controller=_ramp, hold=hold, delay=delay, t_eval=t)
    k = np.floor((t - delay) / hold + 1e-12)
    expected = np.where(t < delay, 1.0, 1.0 + k * hold)  # hover input g = 1 before the first arrival
    np.testing.assert_allclose(res.inputs[:, 0], expected, rtol=0, atol=1e-12)


def test_zero_delay_is_plain_sample_and_hold_bit_for_bit():
    a = pvtol.simulate(PAPER_X0, 10.0, hold=0.02)
    b = pvtol.simulate(PAPER_X0, 10.0, hold=0.02, delay=0.0)
    np.testing.assert_array_equal(a.states, b.states)


def test_delay_changes_the_trajectory_and_a_long_one_destabilizes():
    base = pvtol.simulate(PAPER_X0, 20.0, hold=0.01)
    short = pvtol.simulate(PAPER_X0, 20.0, hold=0.01, delay=0.02)
    assert np.max(np.abs(short.states - base.states)) > 1e-3
    long = pvtol.simulate(PAPER_X0, 20.0, hold=0.01, delay=1.0)
    assert long.status != pvtol.Status.FINISHED or long.final_norm > 1.0


class _Recorder:
    def __init__(self):
        self.seen = []

    def __call__(self, t, s):
        self.seen.append((t, *s[:6]))
        return 1.0, 0.0  # hover: the true state stays at the origin


def test_noise_is_what_the_controller_reads_and_has_the_requested_spread():
    sigma = np.array([0.1, 0.2, 0.01, 0.0, 0.05, 0.3])
    rec = _Recorder()
    pvtol.simulate(HOVER, 20.0, controller=pvtol.PythonController(fn=rec), hold=0.01, noise=sigma, noise_seed=7)
    seen = np.array(rec.seen)[:, 1:]  # the true state is 0 throughout, so this is the noise
    assert len(seen) >= 2000
    np.testing.assert_allclose(seen.std(axis=0), sigma, rtol=0.1)
    assert np.all(np.abs(seen.mean(axis=0)) <= 5 * sigma / np.sqrt(len(seen)) + 1e-15)
    assert np.all(seen[:, 3] == 0.0)  # σ = 0 leaves that state exact


def test_noise_is_reproducible_and_seeded_per_trajectory():
    kw = dict(hold=0.01, noise=0.01)
    a = pvtol.simulate(PAPER_X0, 10.0, noise_seed=3, **kw)
    b = pvtol.simulate(PAPER_X0, 10.0, noise_seed=3, **kw)
    c = pvtol.simulate(PAPER_X0, 10.0, noise_seed=4, **kw)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.states, c.states)
    batch = pvtol.simulate(np.tile(PAPER_X0, (9, 1)), 10.0, noise_seed=3, **kw)  # the parallel kernel
    np.testing.assert_array_equal(batch.states[0], a.states)  # row 0 = stream 0 of the seed
    assert not np.array_equal(batch.states[1], batch.states[0])  # each row its own stream


def test_zero_noise_is_noiseless_bit_for_bit():
    a = pvtol.simulate(PAPER_X0, 10.0, hold=0.01)
    b = pvtol.simulate(PAPER_X0, 10.0, hold=0.01, noise=0.0, noise_seed=11)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(noise=0.1), "hold"),
        (dict(delay=0.1), "hold"),
        (dict(hold=0.01, noise=-0.1), "noise"),
        (dict(hold=0.01, noise=[0.1, 0.1]), "noise"),
        (dict(hold=0.01, noise=float("nan")), "noise"),
        (dict(hold=0.01, delay=-1.0), "delay"),
        (dict(hold=0.01, noise=0.1, noise_seed=-1), "noise_seed"),
        (dict(hold=0.01, noise=0.1, noise_seed=1.5), "noise_seed"),
    ],
)
def test_bad_block_options_are_named(kwargs, word):
    with pytest.raises(PvtolInputError, match=word):
        pvtol.simulate(PAPER_X0, 1.0, **kwargs)


def test_distances_to_the_target_take_theta_modulo_2pi():
    """A roll-over that ends at hover is the same hover: θ = 2π converges, θ = π does not."""
    hover = lambda t, s: (1.0, 0.0)  # noqa: E731
    at_2pi = pvtol.simulate([0, 0, 2 * np.pi, 0, 0, 0], 1.0, controller=hover, converge_tol=1e-6)
    assert at_2pi.status == pvtol.Status.CONVERGED and at_2pi.final_norm < 1e-12
    inverted = lambda t, s: (-1.0, 0.0)  # noqa: E731  (upside down, negative thrust holds altitude)
    at_pi = pvtol.simulate([0, 0, np.pi, 0, 0, 0], 1.0, controller=inverted, converge_tol=1e-6)
    assert at_pi.status != pvtol.Status.CONVERGED and at_pi.final_norm == pytest.approx(np.pi)


def test_the_delay_is_on_the_actuator_not_on_the_controllers_own_states():
    """A controller state with derivative 1 is a clock: it keeps time from t = 0 whatever the delay."""
    clock = pvtol.PythonController(fn=lambda t, s: (1.0, 0.0, 1.0), n_own_states=1)
    t = np.linspace(0, 1, 11)
    for delay in (0.0, 0.3):
        res = pvtol.simulate(HOVER, 1.0, controller=clock, hold=0.1, delay=delay, t_eval=t)
        np.testing.assert_allclose(res.controller_states[:, 0], t, atol=1e-12)
