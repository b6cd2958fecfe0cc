"""Results in SI units, for the figures: a `pvtol.simulation.SIResult` (``res.to_si(aircraft)``)
is drawn in metres, seconds, newtons by every plot and animation of `pvtol.viz`.

`drawable` turns the SIResults among a plot's ``results`` into private SimulationResult views
whose time, states, inputs and target are in SI (their metrics are not: the views are only
drawn, never returned), and says which unit system the labels must use. Normalized and SI
results cannot be mixed in one figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from .._validate import PvtolInputError
from ..model import N_STATES
from ..simulation import SimulationResult, SIResult


def _view(si: SIResult) -> SimulationResult:
    res = si.result
    n, m = res.states_all.shape[:2]
    states = np.array(res.states_all, dtype=float)
    states[..., :N_STATES] = np.reshape(si.states, (n, m, N_STATES))
    ctrl = res.meta.get("controller")
    meta = dict(res.meta, units="si")
    if isinstance(ctrl, dict):
        meta["controller"] = dict(ctrl, target=tuple(float(v) for v in si._target))
    return replace(
        res,
        t=np.asarray(si.t, dtype=float),
        states_all=states,
        inputs_all=np.reshape(np.asarray(si.inputs, dtype=float), res.inputs_all.shape),
        end_times=np.reshape(np.asarray(si.t_end, dtype=float), res.end_times.shape),
        meta=meta,
    )


def drawable(results):
    """(results with every SIResult replaced by its SI view, "si" or "normalized")."""
    if isinstance(results, SIResult):
        return _view(results), "si"
    if isinstance(results, Mapping):
        kinds = {isinstance(v, SIResult) for v in results.values()}
        converted = {k: _view(v) if isinstance(v, SIResult) else v for k, v in results.items()}
    elif isinstance(results, Sequence) and not isinstance(results, (str, bytes)):
        kinds = {isinstance(v, SIResult) for v in results}
        converted = [_view(v) if isinstance(v, SIResult) else v for v in results]
    else:
        return results, "normalized"
    if kinds == {True, False}:
        raise PvtolInputError(
            "results: SI results (res.to_si(aircraft)) and normalized ones cannot share a figure; "
            "convert them all with to_si, or none"
        )
    return converted, "si" if kinds == {True} else "normalized"


def units_of(result: SimulationResult) -> str:
    """The unit system a (view of a) result is in."""
    return "si" if result.meta.get("units") == "si" else "normalized"
