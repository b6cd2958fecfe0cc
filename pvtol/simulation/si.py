"""A simulation's result in SI units, for a physical aircraft (`pvtol.Aircraft`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError, file_path
from ..model import N_STATES, STATE_NAMES
from ..model.aircraft import INPUT_UNITS, STATE_UNITS, Aircraft

#: columns of SIResult.to_csv: name [unit]
CSV_COLUMNS = (("t", "s"),) + tuple(zip(STATE_NAMES, STATE_UNITS)) + (("thrust", "N"), ("moment", "N m"), ("F1", "N"))
#: relative difference allowed between the simulated plant and the aircraft's (rounding of the map)
PLANT_RTOL = 1e-12


@dataclass(frozen=True, eq=False)
class SIResult:
    """A `pvtol.SimulationResult` converted to SI by a `pvtol.Aircraft`.

    Made by SimulationResult.to_si(aircraft); its methods raise PvtolInputError for bad arguments
    (an unwritable path).

    Parameters
    ----------
    t : numpy.ndarray
        The output times [s], (M,).
    states : numpy.ndarray
        x [m], y [m], θ [rad], ẋ [m/s], ẏ [m/s], θ̇ [rad/s]; (M, 6) or (N, M, 6).
    inputs : numpy.ndarray
        Thrust F2 [N] and rolling moment τ = r F1 [N m]; (M, 2) or (N, M, 2).
    lateral_force : numpy.ndarray
        F1 [N], (M,) or (N, M) (python-control's first input; 0 when r = inf).
    t_end : numpy.ndarray or float
        When each trajectory ended [s].
    aircraft : pvtol.Aircraft
        The aircraft of the conversion.
    result : SimulationResult
        The normalized result it was made from.
    """

    t: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    lateral_force: np.ndarray
    t_end: np.ndarray | float
    aircraft: Aircraft
    result: object

    @classmethod
    def of(cls, result, aircraft: Aircraft | None = None) -> SIResult:
        """The SI form of a normalized result (what ``result.to_si(aircraft)`` returns).

        Parameters
        ----------
        result : SimulationResult
            A result simulated for the aircraft (``**aircraft.plant_kwargs()``).
        aircraft : pvtol.Aircraft, optional
            The aircraft; default: the one the result records in its meta.

        Returns
        -------
        SIResult
            The result's times, states, inputs, lateral force and end times in SI units.

        Raises
        ------
        PvtolInputError
            If no aircraft is given and the result records none, for an aircraft that is not a
            `pvtol.Aircraft`, or if a trajectory's plant (eps, gravity, drag) is not the aircraft's.
        """
        if aircraft is None:
            recorded = result.meta.get("aircraft")
            if recorded is None:
                raise PvtolInputError(
                    "aircraft: this result records no aircraft; pass one, e.g. "
                    "result.to_si(pvtol.Aircraft(m=4, J=0.0475, r=0.25))"
                )
            aircraft = Aircraft.from_dict(recorded)
        if not isinstance(aircraft, Aircraft):
            raise PvtolInputError(f"aircraft must be pvtol.Aircraft, got {type(aircraft).__name__}")
        want = np.array([aircraft.eps, 1.0, aircraft.drag])
        plant = np.asarray(result.plant, dtype=float)
        if not np.all(np.abs(plant - want) <= PLANT_RTOL * np.maximum(1.0, np.abs(want))):
            i = int(np.argmax(np.any(np.abs(plant - want) > PLANT_RTOL * np.maximum(1.0, np.abs(want)), axis=1)))
            raise PvtolInputError(
                f"aircraft: trajectory {i} was simulated with eps {plant[i, 0]:.6g}, gravity {plant[i, 1]:.6g}, "
                f"drag {plant[i, 2]:.6g}, but aircraft {aircraft._describe()} is eps {want[0]:.6g}, gravity 1, drag "
                f"{want[2]:.6g}: simulate with **aircraft.plant_kwargs() (or pass the aircraft it was simulated for)"
            )
        # scaled directly (not through the validating conversions): samples after a trajectory's end are NaN
        u = result.inputs
        return cls(
            t=result.t * aircraft.time_unit,
            states=result.states * aircraft.state_scale,
            inputs=u * aircraft.input_scale,
            lateral_force=u[..., 1] * (aircraft.moment_unit / aircraft.r),
            t_end=result.t_end * aircraft.time_unit,
            aircraft=aircraft,
            result=result,
        )

    @property
    def single(self) -> bool:
        return self.result.single

    @property
    def status_names(self):
        return self.result.status_names

    def summary(self) -> str:
        """One line in SI (worst over a batch): status, when the runs ended, the final distance to
        the target, the peaks of the applied thrust and rolling moment (over the integrator's
        steps and the output times, as SimulationResult.summary)."""
        res = self.result
        counts = res.status_names if res.single else ", ".join(f"{k} {v}" for k, v in res.status_counts().items() if v)

        def worst(reduce, values):
            v = np.asarray(values, dtype=float).ravel()
            v = v[~np.isnan(v)]
            return reduce(v) if v.size else np.nan

        final = np.array([_last_finite(row) for row in self.states.reshape(-1, self.t.size, N_STATES)])
        dist = np.hypot(final[:, 0] - self._target[0], final[:, 1] - self._target[1])
        res, ac = self.result, self.aircraft
        return (
            f"{counts}; aircraft {ac._describe()} (eps {ac.eps:.4g}, T {ac.time_unit:.4g} s); "
            f"ended at {worst(np.max, self.t_end):.4g} s; final distance to target {worst(np.max, dist):.3g} m; "
            f"peak thrust {worst(np.max, res.peak_u1) * ac.weight:.4g} N, "
            f"min thrust {worst(np.min, res.min_u1) * ac.weight:.4g} N, "
            f"peak |moment| {worst(np.max, res.peak_u2) * ac.moment_unit:.4g} N m"
        )

    @property
    def _target(self) -> np.ndarray:
        """The controller's hover point (x*, y*) [m] (the origin if the result does not record it)."""
        ctrl = self.result.meta.get("controller")
        target = ctrl.get("target") if isinstance(ctrl, dict) else None
        try:
            xy = np.asarray(target, dtype=float).reshape(2)
        except (TypeError, ValueError):
            xy = np.zeros(2)
        return xy * self.aircraft.length_unit

    # -- files
    def to_csv(self, path) -> Path:
        """Write a CSV with header ``t [s],x [m],...,thrust [N],moment [N m],F1 [N]`` (a batch: a
        leading ``trajectory`` column).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write, in an existing folder.

        Returns
        -------
        pathlib.Path
            The path written (whole or not at all, see `pvtol.simulation.atomic_write`).

        Raises
        ------
        PvtolInputError
            For a path that cannot be written.
        """
        from .result import atomic_write

        n, m = len(self.result), self.t.size
        states = self.states.reshape(n, m, N_STATES)
        inputs = self.inputs.reshape(n, m, 2)
        lateral = self.lateral_force.reshape(n, m, 1)
        table = np.concatenate([np.broadcast_to(self.t[None, :, None], (n, m, 1)), states, inputs, lateral], axis=-1)
        header = [f"{name} [{unit}]" for name, unit in CSV_COLUMNS]
        fmt = ["%.10g"] * len(CSV_COLUMNS)
        if not self.single:
            table = np.concatenate([np.broadcast_to(np.arange(n)[:, None, None], (n, m, 1)), table], axis=-1)
            header, fmt = ["trajectory"] + header, ["%d"] + fmt
        table = table.reshape(n * m, -1)
        return atomic_write(
            path, lambda tmp: np.savetxt(tmp, table, delimiter=",", header=",".join(header), comments="", fmt=fmt)
        )

    def save(self, path) -> Path:
        """Write an .npz that is the normalized result (``SimulationResult.load`` reads it, and its
        ``to_si()`` finds the aircraft in it) plus the SI arrays ``si_t``, ``si_states``,
        ``si_inputs``, ``si_lateral_force``, their units in the metadata's ``si_units``.

        Parameters
        ----------
        path : str or os.PathLike
            A file name ending in .npz, in an existing folder.

        Returns
        -------
        pathlib.Path
            The path written (whole or not at all, see `pvtol.simulation.atomic_write`).

        Raises
        ------
        PvtolInputError
            For another suffix or a path that cannot be written.
        """
        from .result import _ARRAYS, atomic_write

        path = file_path("path", path)
        if path.suffix.lower() != ".npz":
            raise PvtolInputError(f"save() writes .npz files; got {path.name!r}")
        res = self.result
        meta = {
            **res.meta,
            "single": res.single,
            "aircraft": self.aircraft.to_dict(),
            "si_units": {
                "si_t": "s",
                "si_states": list(STATE_UNITS),
                "si_inputs": [f"thrust [{INPUT_UNITS[0]}]", f"rolling moment [{INPUT_UNITS[1]}]"],
                "si_lateral_force": "N",
            },
        }
        arrays = {name: getattr(res, name) for name in _ARRAYS}
        si = {
            "si_t": self.t,
            "si_states": self.states,
            "si_inputs": self.inputs,
            "si_lateral_force": self.lateral_force,
        }
        text = json.dumps(meta)  # as SimulationResult.save: ±inf bounds are written as JSON's Infinity

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, meta=np.array(text), **arrays, **si)

        return atomic_write(path, write)


def _last_finite(rows: np.ndarray) -> np.ndarray:
    """The last row without NaN (the state when a trajectory ended), or NaNs."""
    ok = ~np.isnan(rows).any(axis=1)
    return rows[ok][-1] if ok.any() else np.full(rows.shape[1], np.nan)
