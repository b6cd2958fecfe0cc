"""What the path plot and the animations share: the runs to draw, their labels, the states
between the samples, the scale of the input arrows."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import PvtolInputError, _show
from ..model import N_STATES
from ..simulation import SimulationResult
from ._units import drawable, units_of

#: most runs one figure or animation draws (a larger batch: pick trajectories with result.trajectory(i))
MAX_RUNS = 32
#: the state columns drawn and the columns of their time derivatives
_POSE, _RATES = (0, 1, 2), (3, 4, 5)


@dataclass(frozen=True)
class Run:
    """One trajectory to draw: its label, its result (single), the samples where its state is finite."""

    label: str
    result: SimulationResult
    t: np.ndarray  # (K,) times of the finite samples
    states: np.ndarray  # (K, 6)
    inputs: np.ndarray  # (K, 2), NaN where the applied input is not known
    controller: str
    eps: float
    status: str
    target: tuple[float, float] | None
    units: str = "normalized"  # "si" for a result converted with to_si (drawn in m, s, N)

    @property
    def t_last(self) -> float:
        """The last time at which the state is known."""
        return float(self.t[-1])


def _controller_name(result: SimulationResult) -> str:
    ctrl = result.meta.get("controller")
    name = ctrl.get("name") if isinstance(ctrl, dict) else None
    return name if isinstance(name, str) else "unknown"


def _target(result: SimulationResult):
    ctrl = result.meta.get("controller")
    target = ctrl.get("target") if isinstance(ctrl, dict) else None
    try:
        x, y = (float(v) for v in target)
    except (TypeError, ValueError):
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def describe(controller: str, eps: float, *, law: bool = True) -> str:
    """'paper law, ε = 0.3'"""
    return f"{controller}{' law' if law else ''}, ε = {eps:g}"


def runs(results, labels=None) -> list[Run]:
    """The single trajectories of a result, a batch, a sequence or a mapping {label: result}, each
    with its finite samples and a label: the given one, or what tells it apart from the others
    (its ε, its controller or both). Results converted with ``to_si`` are drawn in SI."""
    results, _ = drawable(results)
    if isinstance(results, Mapping):
        if labels is not None:
            raise PvtolInputError("labels: give labels either as the mapping's keys or as labels=, not both")
        items = [(str(k), v) for k, v in results.items()]
    elif isinstance(results, SimulationResult):
        items = [(None, results)]
    elif isinstance(results, Sequence) and not isinstance(results, (str, bytes)):
        items = [(None, r) for r in results]
    else:
        raise PvtolInputError(
            f"results must be a SimulationResult, a sequence or a mapping of them; got {_show(results)}"
        )
    flat = []
    for key, r in items:
        if not isinstance(r, SimulationResult):
            raise PvtolInputError(f"results must hold SimulationResult objects; got {_show(r)}")
        if len(flat) + len(r) > MAX_RUNS:
            raise PvtolInputError(
                f"results: more than {MAX_RUNS} trajectories to draw; pick some with result.trajectory(i)"
            )
        flat.extend((key, s) for s in ([r] if r.single else [r.trajectory(i) for i in range(len(r))]))
    if not flat:
        raise PvtolInputError("results is empty; give at least one SimulationResult")
    if labels is not None:
        if isinstance(labels, str) or not isinstance(labels, Sequence):
            raise PvtolInputError(f"labels must be a list of strings, one per trajectory; got {_show(labels)}")
        if len(labels) != len(flat):
            raise PvtolInputError(f"labels: got {len(labels)} labels for {len(flat)} trajectories")
        flat = [(str(lab), s) for lab, (_, s) in zip(labels, flat)]
    names = [_controller_name(s) for _, s in flat]
    eps = [float(s.eps) for _, s in flat]
    out = []
    for (key, s), name, e in zip(flat, names, eps):
        if key is None:
            parts = ([name] if len(set(names)) > 1 else []) + ([f"ε = {e:g}"] if len(set(eps)) > 1 else [])
            key = ", ".join(parts) or describe(name, e)
        states = s.states
        ok = np.all(np.isfinite(states), axis=1)
        if not ok.any():
            raise PvtolInputError(f"results: trajectory {key!r} has no finite state to draw")
        out.append(Run(key, s, s.t[ok], states[ok], s.inputs[ok], name, e, s.status_names, _target(s), units_of(s)))
    return out


def common_title(rs: list[Run]) -> str:
    """What every run shares (controller, ε), for a title: 'paper law, ε = 0.3', 'paper law', ''."""
    names, eps = {r.controller for r in rs}, {r.eps for r in rs}
    parts = ([f"{next(iter(names))} law"] if len(names) == 1 else []) + (
        [f"ε = {next(iter(eps)):g}"] if len(eps) == 1 else []
    )
    return ", ".join(parts)


def interpolate(run: Run, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The run's states (len(times), 6) and inputs (len(times), 2) at times, and whether each
    time is past the run's last known state.

    Between two samples, x, y and θ follow the cubic Hermite interpolant of their values and their
    derivatives ẋ, ẏ, θ̇ (which the state carries), so a coarse output grid still moves smoothly
    and to fourth order in the sample spacing; the velocities and the inputs are interpolated
    linearly. Before the first sample the first is held, after the last the last (ended = True)."""
    t, s = run.t, run.states
    times = np.asarray(times, dtype=float)
    ended = times > run.t_last
    if t.size == 1:
        return (np.repeat(s[:1], times.size, axis=0), np.repeat(run.inputs[:1], times.size, axis=0), ended)
    tc = np.clip(times, t[0], t[-1])
    k = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, t.size - 2)
    h = t[k + 1] - t[k]
    u = (tc - t[k]) / h
    out = s[k] + u[:, None] * (s[k + 1] - s[k])  # linear, for every column
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    for p, d in zip(_POSE, _RATES):
        out[:, p] = h00 * s[k, p] + h10 * h * s[k, d] + h01 * s[k + 1, p] + h11 * h * s[k + 1, d]
    at_sample = u == 0.0  # exactly on a sample: its values, bit for bit
    out[at_sample] = s[k[at_sample]]
    uin = run.inputs
    inputs = uin[k] + u[:, None] * (uin[k + 1] - uin[k])
    inputs[at_sample] = uin[k[at_sample]]
    last = tc == t[-1]
    out[last], inputs[last] = s[-1], uin[-1]
    return out[:, :N_STATES], inputs, ended


def input_scales(rs: list[Run], size: float) -> tuple[float, float]:
    """(thrust_scale, moment_scale) for AircraftDrawing: the largest |u1| of the runs draws an
    arrow of 2.5 half-spans, the largest |u2| sweeps 270°; inputs of hover (u1 = g) and less stay
    visible because the scale is linear."""
    u = np.concatenate([r.inputs for r in rs])
    peaks = [float(np.nanmax(np.abs(u[:, j]))) if np.isfinite(u[:, j]).any() else 0.0 for j in range(2)]
    thrust = 2.5 * size / peaks[0] if peaks[0] > 0 else size
    moment = 1.5 * math.pi / peaks[1] if peaks[1] > 0 else math.pi / 4
    return thrust, moment


def extent(rs: list[Run]) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) over the runs' finite samples."""
    xy = np.concatenate([r.states[:, :2] for r in rs])
    return float(xy[:, 0].min()), float(xy[:, 0].max()), float(xy[:, 1].min()), float(xy[:, 1].max())


def default_size(rs: list[Run]) -> float:
    """The aircraft's half-span: 5 % of the larger side of the paths' box (0.25 for a run that stays put)."""
    x0, x1, y0, y1 = extent(rs)
    span = max(x1 - x0, y1 - y0)
    return 0.05 * span if span > 0 and math.isfinite(span) else 0.25
