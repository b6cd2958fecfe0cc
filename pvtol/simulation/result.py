"""The one result type of a simulation (its file is written and read by `result_io`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError, _show
from .._version import __version__
from ..integrators import Status
from ..integrators import kernel as K
from ..model import INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES
from . import result_io
from .result_io import _ARRAYS, atomic_write  # noqa: F401 (imported from here by pvtol.simulation and si)

CSV_HEADER = ("t",) + STATE_NAMES + INPUT_NAMES


def plain_copy(value):
    """A deep copy of plain data (dicts, lists, tuples of numbers, strings, None), fast for
    those; anything else is copied by copy.deepcopy."""
    kind = type(value)
    if kind in (float, int, str, bool, type(None)):
        return value
    if kind is dict:
        return {k: plain_copy(v) for k, v in value.items()}
    if kind is list:
        return [plain_copy(v) for v in value]
    if kind is tuple:
        return tuple(plain_copy(v) for v in value)
    import copy

    return copy.deepcopy(value)


def result_meta(description: dict) -> dict:
    """What a simulation result's meta holds: the pvtol version, the state and input names, then
    the run's description (a Simulator's meta)."""
    return {
        "pvtol_version": __version__,
        "state_names": list(STATE_NAMES),
        "input_names": list(INPUT_NAMES),
        **description,
    }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Times, states, inputs and outcome of every trajectory of a simulation.

    Shapes follow x0: for a single x0 of shape (6,), ``states`` is (M, 6) and per-trajectory
    values are scalars; for a batch, ``states`` is (N, M, 6) and per-trajectory values (N,).
    Samples after a trajectory ended (``t_end``) are NaN. Peaks, minima and the control effort
    are taken over the accepted integration steps and output times.

    Made by simulate (and load), not by hand: the fields are the kernel's output arrays and the
    run's description; each result owns its arrays and its meta (changing them changes no other
    result). Methods raise PvtolInputError for bad arguments (an index out of range, an
    unwritable path, a file that is not a result).

    Parameters
    ----------
    t : numpy.ndarray
        The output times (M,).
    states_all : numpy.ndarray
        (N, M, 6 + controller states): the plant's states, then the controller's own.
    inputs_all : numpy.ndarray
        (N, M, 2): the applied inputs (after actuator limits and hold).
    metrics : numpy.ndarray
        (N, k): peaks, minima, effort, settling time and final norm (the layout of
        ``pvtol.integrators.kernel.metric_layout``).
    counts : numpy.ndarray
        (N, 3): accepted steps, rejected steps, field evaluations.
    status_codes : numpy.ndarray
        (N,): each trajectory's status code (``pvtol.Status``).
    end_times : numpy.ndarray
        (N,): when each trajectory ended (see ``t_end``).
    plant : numpy.ndarray
        (N, 3): the true eps, gravity and drag of each trajectory.
    single : bool
        Whether the run had a single x0 of shape (6,) (per-trajectory values are then scalars).
    meta : dict
        The run's description (plant, controller, method, tolerances, version, names).
    """

    t: np.ndarray
    states_all: np.ndarray  # (N, M, 6 + controller states)
    inputs_all: np.ndarray  # (N, M, 2): applied (after actuator limits / hold)
    metrics: np.ndarray  # (N, k): see pvtol.integrators.kernel.metric_layout
    counts: np.ndarray  # (N, 3): accepted steps, rejected steps, field evaluations
    status_codes: np.ndarray  # (N,)
    end_times: np.ndarray  # (N,): when each trajectory ended (see t_end)
    plant: np.ndarray  # (N, 3): true eps, gravity and drag of each trajectory
    single: bool = False
    meta: dict = field(default_factory=dict)

    @classmethod
    def _of_run(cls, t, Y, U, metrics, counts, status, end_times, plant, single, meta_source):
        """A Simulator's result, made without the dataclass's __init__ (its object.__setattr__ per
        field is a large part of a short run's Python time): the arrays are the run's own; ``meta``
        is made on first read, a copy of meta_source (the Simulator's description, never changed)."""
        self = object.__new__(cls)
        self.__dict__.update(
            t=t,
            states_all=Y,
            inputs_all=U,
            metrics=metrics,
            counts=counts,
            status_codes=status,
            end_times=end_times,
            plant=plant,
            single=single,
            _meta_source=meta_source,
        )
        return self

    def __getattr__(self, name):
        # called only for an attribute not found otherwise: the meta of a result made by _of_run,
        # on its first read (setdefault: two threads reading it at once get one dict)
        d = self.__dict__
        if name == "meta" and "_meta_source" in d:
            return d.setdefault("meta", plain_copy(d["_meta_source"]))
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # -- shape helpers
    def _one(self, arr):
        return arr[0] if self.single else arr

    def __len__(self) -> int:
        return self.states_all.shape[0]

    def trajectory(self, i: int) -> SimulationResult:
        """Trajectory i of a batch as a single-trajectory result.

        Parameters
        ----------
        i : int
            The trajectory's index (negative counts from the end).

        Returns
        -------
        SimulationResult
            A single-trajectory result whose meta records that trajectory's plant.

        Raises
        ------
        PvtolInputError
            For an index that is not a whole number or is out of range.
        """
        n = len(self)
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise PvtolInputError(f"trajectory index must be a whole number, got {_show(i)}")
        if not -n <= i < n:
            raise PvtolInputError(f"trajectory index {i} out of range for a batch of {n}")
        i %= n
        sl = slice(i, i + 1)
        meta = {
            **self.meta,
            "plant": {
                "eps": float(self.plant[i, 0]),
                "gravity": float(self.plant[i, 1]),
                "drag": float(self.plant[i, 2]),
            },
        }
        return replace(
            self,
            states_all=self.states_all[sl],
            inputs_all=self.inputs_all[sl],
            metrics=self.metrics[sl],
            counts=self.counts[sl],
            status_codes=self.status_codes[sl],
            end_times=self.end_times[sl],
            plant=self.plant[sl],
            single=True,
            meta=meta,
        )

    # -- time series
    @property
    def states(self) -> np.ndarray:
        """Plant states (x, y, θ, ẋ, ẏ, θ̇) at ``t``."""
        return self._one(self.states_all[..., :N_STATES])

    @property
    def inputs(self) -> np.ndarray:
        """Applied inputs (u1, u2) at ``t``."""
        return self._one(self.inputs_all)

    @property
    def controller_states(self) -> np.ndarray:
        return self._one(self.states_all[..., N_STATES:])

    # -- outcome
    @property
    def status(self):
        """Status code(s); compare with pvtol.Status."""
        return self._one(self.status_codes)

    @property
    def t_end(self):
        """When each trajectory ended: t_final, or the time of its status."""
        return self._one(self.end_times)

    @property
    def status_names(self) -> list[str] | str:
        names = [Status(int(c)).name.lower() for c in self.status_codes]
        return names[0] if self.single else names

    def status_counts(self) -> dict[str, int]:
        return {s.name.lower(): int(np.sum(self.status_codes == s)) for s in Status}

    def _metric(self, key):
        lay = K.metric_layout(N_INPUTS, N_STATES)[key]
        return self.metrics[:, lay]

    def _peak_abs_input(self, i: int):
        return self._one(np.maximum(np.abs(self._metric("u_max")[:, i]), np.abs(self._metric("u_min")[:, i])))

    @property
    def peak_u1(self):
        """max |u1| of the applied thrust."""
        return self._peak_abs_input(0)

    @property
    def min_u1(self):
        return self._one(self._metric("u_min")[:, 0])

    @property
    def peak_u2(self):
        """max |u2| of the applied rolling moment."""
        return self._peak_abs_input(1)

    @property
    def max_abs_theta(self):
        return self._one(self._metric("state_absmax")[:, 2])

    @property
    def effort(self):
        """∫ ‖u − u_hover‖² dt of the applied input."""
        return self._one(self._metric("effort"))

    @property
    def settling_time(self):
        """When ‖state − target‖ fell below settle_tol for good (NaN if it did not)."""
        return self._one(self._metric("t_settle"))

    @property
    def final_norm(self):
        """‖state − target‖ at t_end."""
        return self._one(self._metric("final_norm"))

    @property
    def n_steps(self):
        return self._one(self.counts[:, K.C_ACCEPTED])

    @property
    def n_rejected(self):
        return self._one(self.counts[:, K.C_REJECTED])

    @property
    def nfev(self):
        """Evaluations of the right-hand side (plant field and law), per trajectory: scipy's name."""
        return self._one(self.counts[:, K.C_EVALS])

    @property
    def n_evals(self):
        """Deprecated alias of `nfev` (scipy's name), kept so that older code still runs."""
        warnings.warn(
            "SimulationResult.n_evals is deprecated: use nfev (the same counts, scipy's name)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.nfev

    @property
    def eps(self):
        return self._one(self.plant[:, 0])

    @property
    def drag(self):
        """The plant's linear drag (0: the paper's model)."""
        return self._one(self.plant[:, 2])

    def status_text(self) -> str:
        """A single run's status ("finished", "converged at t = 12.3"), a batch's counts
        ("finished 3, diverged 1"): the head of `summary`."""
        if self.single:
            name = self.status_names
            return name if name == "finished" else f"{name} at t = {float(self.t_end):.4g}"
        return ", ".join(f"{k} {v}" for k, v in self.status_counts().items() if v)

    def summary(self) -> str:
        """One line: the status (a batch: the status counts), final ‖state‖, peak inputs (worst
        over the batch)."""
        counts = self.status_text()

        def worst(reduce, values):  # nan when every value is nan (a state that blew up at once)
            v = np.atleast_1d(values)
            v = v[~np.isnan(v)]
            return reduce(v) if v.size else np.nan

        return (
            f"{counts}; final |state| {worst(np.max, self.final_norm):.3g}; "
            f"peak |u1| {worst(np.max, self.peak_u1):.4g}, "
            f"min u1 {worst(np.min, self.min_u1):.4g}, "
            f"peak |u2| {worst(np.max, self.peak_u2):.4g}"
        )

    def to_si(self, aircraft=None):
        """This result in SI units for an aircraft.

        Parameters
        ----------
        aircraft : pvtol.Aircraft, optional
            The aircraft the result was simulated for (``**aircraft.plant_kwargs()``); default: the
            one the result records, as a file saved by ``pvtol simulate --aircraft`` does.

        Returns
        -------
        pvtol.simulation.SIResult
            t [s], states [m, m, rad, m/s, m/s, rad/s], inputs (thrust [N], rolling moment [N m])
            and the lateral force F1 [N].

        Raises
        ------
        PvtolInputError
            If no aircraft is given and the result records none, or the result was not simulated
            for that aircraft.
        """
        from .si import SIResult

        return SIResult.of(self, aircraft)

    # -- pictures
    def animate(self, **kwargs):
        """An animation of this result's trajectories.

        Parameters
        ----------
        **kwargs
            The keywords of ``pvtol.viz.animate``.

        Returns
        -------
        pvtol.viz.animate.Animation
            The animation: save it as .gif/.mp4/.html, or show it in a notebook.
        """
        from ..viz.animate import animate  # viz sits above simulation: imported only when called

        return animate(self, **kwargs)

    # -- files
    def save(self, path) -> Path:
        """Write a .npz with the arrays and JSON metadata (parameters, controller, method, version).

        Parameters
        ----------
        path : str or os.PathLike
            A file name ending in .npz, in an existing folder.

        Returns
        -------
        pathlib.Path
            The path written (whole or not at all, see `atomic_write`).

        Raises
        ------
        PvtolInputError
            For another suffix or a path that cannot be written.
        """
        return result_io.save(self, path)

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read a result written by `save`, checking that its contents are possible.

        Parameters
        ----------
        path : str or os.PathLike
            The .npz file.

        Returns
        -------
        SimulationResult
            The result.

        Raises
        ------
        PvtolInputError
            For a missing file, one that is not a readable archive, or contents that no simulation
            writes (the message says which).
        """
        return result_io.load(cls, path)

    def to_pandas(self):
        """A pandas DataFrame of the time series (needs pandas: ``pip install "pvtol[pandas]"``).

        Columns: the states x, y, theta, x_dot, y_dot, theta_dot and the applied inputs u1, u2
        (the columns of `to_csv`; a controller's own states stay in ``controller_states``).
        A single trajectory is indexed by ``t``; a batch by a MultiIndex (``trajectory``, ``t``),
        so ``df.loc[i]`` is trajectory i (as ``trajectory(i).to_pandas()``) and
        ``df.reset_index()`` the tidy frame of the CSV. Rows after a trajectory ended are kept,
        NaN (``df.dropna()`` drops them). For python-control's (signal, time) layout see
        ``pvtol.interop.control.to_timeresponse``."""
        from .._optional import require

        pd = require("pandas", "pandas", "SimulationResult.to_pandas()")
        n, m = len(self), self.t.size
        table = np.concatenate([self.states_all[..., :N_STATES], self.inputs_all], axis=-1).reshape(n * m, -1)
        columns = list(STATE_NAMES + INPUT_NAMES)
        if self.single:
            index = pd.Index(self.t.copy(), name="t")
        else:
            index = pd.MultiIndex.from_arrays(
                [np.repeat(np.arange(n), m), np.tile(self.t, n)], names=["trajectory", "t"]
            )
        return pd.DataFrame(table.copy(), index=index, columns=columns)

    def to_csv(self, path) -> Path:
        """Write a CSV with header t,x,y,theta,x_dot,y_dot,theta_dot,u1,u2 (batches: a leading
        ``trajectory`` column).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write, in an existing folder.

        Returns
        -------
        pathlib.Path
            The path written (whole or not at all, see `atomic_write`).

        Raises
        ------
        PvtolInputError
            For a path that cannot be written.
        """
        n, m = len(self), self.t.size
        table = np.concatenate(
            [np.broadcast_to(self.t[None, :, None], (n, m, 1)), self.states_all[..., :N_STATES], self.inputs_all],
            axis=-1,
        )
        header = list(CSV_HEADER)
        if not self.single:
            table = np.concatenate([np.broadcast_to(np.arange(n)[:, None, None], (n, m, 1)), table], axis=-1)
            header = ["trajectory"] + header
        table = table.reshape(n * m, -1)
        fmt = (["%d"] if not self.single else []) + ["%.10g"] * len(CSV_HEADER)
        return atomic_write(
            path, lambda tmp: np.savetxt(tmp, table, delimiter=",", header=",".join(header), comments="", fmt=fmt)
        )
