"""python-control interop: the PVTOL plant and every controller as ``control.NonlinearIOSystem``.

Needs the optional package python-control (``pip install "pvtol[control]"``); it is imported
here only, when a function needs it, so ``import pvtol`` never loads it.

- `plant_system`: eq. (1) as an ``nlsys`` with states x, y, theta, x_dot, y_dot,
  theta_dot, inputs u1, u2, the states as outputs, and the parameters of
  `pvtol.model.Params` (eps, gravity, …) as its ``params``, so that
  ``input_output_response(..., params={"eps": 0.3})`` flies another plant. The right-hand
  side is `pvtol.model.vector_field`, the package's own expression.
- `controller_system`: any registered controller (a name with its options, or a
  `pvtol.controllers.Controller`) as an ``nlsys`` from the six plant states to
  (u1, u2): a static law is a stateless system whose output map is the law; a controller with
  its own states (``hauser``, ``flatness``: ξ, ξ̇) has them as states, their derivatives as its
  update. Both evaluate the controller's compiled law, the one ``pvtol.simulate`` runs.
  The controller keeps its own nominal model: plant parameters passed at simulation time do
  not reach it.
- `closed_loop_system`: the two closed by ``control.interconnect`` (with a saturation
  block between them when actuator limits are given, as ``simulate``'s ``u_min``/``u_max``);
  outputs the plant states and the applied inputs. `initial_state` stacks a plant state
  and the controller's initial states into its initial state.
- `lqr_controller`: the LQR law around hover with a given 2 × 6 gain (e.g. from
  ``control.lqr`` on `pvtol.model.linearize`).
- `to_timeresponse`: a `pvtol.SimulationResult` as ``control.TimeResponseData``
  in python-control's (signal, time) layout, with named signals.

Not exported: sample-and-hold, measurement noise and input delay (``simulate``'s ``hold``,
``noise``, ``delay``) stay the simulator's blocks; and python-control has no per-trajectory
status: a law evaluated outside its domain (where ``simulate`` reports ``left_domain``) raises
PvtolInputError naming the time and the reason (NaN inputs would not do: python-control's
interconnection takes a NaN for an algebraic loop).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from .._optional import require
from .._validate import PvtolInputError, _show, finite_array
from ..controllers import Controller, LQRController, make
from ..controllers.python import PYTHON_ERROR
from ..integrators import Status
from ..model import INPUT_NAMES, N_INPUTS, N_STATES, STATE_NAMES, Params, vector_field
from ..simulation import SimulationResult
from ..simulation.options import _bounds  # the actuator bounds as Limits checks them

#: default names of the blocks (python-control addresses signals as "system.signal")
PLANT_NAME = "pvtol"
SATURATION_NAME = "actuators"
CLOSED_LOOP_NAME = "pvtol_closed_loop"
_PARAM_NAMES = tuple(f.name for f in fields(Params))


def _control():
    return require("control", "control", "pvtol.interop.control (python-control interop)")


def _name(name, default: str) -> str:
    if name is None:
        return default
    if not isinstance(name, str) or not name or "." in name:
        raise PvtolInputError(f"name must be a non-empty string without '.', got {_show(name)}")
    return name


class _PlantField:
    """updfcn(t, x, u, params) of the plant: vector_field with the Params of ``params``."""

    def __init__(self):
        self._params: dict[tuple, Params] = {}

    def params(self, values: dict) -> Params:
        # only the keys Params knows: in an interconnection every block sees every block's params
        key = tuple((k, values[k]) for k in _PARAM_NAMES if k in values)
        try:
            hash(key)
        except TypeError:  # e.g. an array: Params says what it needs
            return Params(**dict(key))
        if key not in self._params:
            if len(self._params) >= 64:  # a sweep over many values: keep the cache small
                self._params.clear()
            self._params[key] = Params(**dict(key))
        return self._params[key]

    def __call__(self, t, x, u, values):
        return vector_field(x, u, self.params(values))


def plant_system(params: Params = Params(), *, name: str = PLANT_NAME):
    """The PVTOL plant, eq. (1), as a ``control.NonlinearIOSystem``.

    States x, y, theta, x_dot, y_dot, theta_dot; inputs u1, u2; outputs the states (same names).

    Parameters
    ----------
    params : Params
        The default parameter values (``sys.params``, e.g. {"eps": 0.0, "gravity": 1.0, "drag": 0.0});
        python-control lets any of them be overridden at simulation or linearization time
        (``params={"eps": 0.3}``).
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        The plant.

    Raises
    ------
    PvtolInputError
        For params that are not a `pvtol.Params`, or a name that is empty or contains '.'.
    ImportError
        When python-control is not installed (``pip install "pvtol[control]"``).
    """
    ct = _control()
    params = Params.check(params)
    return ct.nlsys(
        _PlantField(),
        lambda t, x, u, p: np.asarray(x, dtype=float),
        inputs=list(INPUT_NAMES),
        states=list(STATE_NAMES),
        outputs=list(STATE_NAMES),
        name=_name(name, PLANT_NAME),
        params={k: getattr(params, k) for k in _PARAM_NAMES},
    )


class _LawBlock:
    """The controller's compiled law evaluated at one (plant state, own states): (u, ds).

    Remembers its last evaluation: python-control evaluates a block's output several times per
    right-hand side (and the update once more) at the same arguments."""

    def __init__(self, ctrl: Controller):
        self.ctrl = ctrl
        self.law = ctrl.law
        self.p = np.ascontiguousarray(ctrl.params_array(), dtype=float)
        self.nc = ctrl.n_states
        self._last = None

    def __call__(self, t, own, plant):
        plant = np.asarray(plant, dtype=float).reshape(-1)
        own = np.asarray(own, dtype=float).reshape(-1)
        key = (float(t), plant.tobytes(), own.tobytes())
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        s = np.zeros(N_STATES + self.nc)
        s[:N_STATES] = plant
        s[N_STATES:] = own
        u = np.zeros(N_INPUTS)
        ds = np.zeros(N_STATES + self.nc)
        if not np.all(np.isfinite(s)):
            raise PvtolInputError(
                f"controller {self.ctrl.name!r} at t = {t:.6g}: the state {_show(s.tolist())} is not finite"
            )
        status = self.law(float(t), s, self.p, u, ds)
        if status == PYTHON_ERROR and (exc := getattr(self.ctrl, "take_error", lambda: None)()) is not None:
            raise exc
        if status != 0:
            # the state the trajectory reached, not its start: the domain's own hint (about x0) is dropped
            why = (self.ctrl.domain_error(s[None, :N_STATES]) or "").replace(" (row 0)", "").partition("; ")[0]
            raise PvtolInputError(
                f"controller {self.ctrl.name!r} at t = {t:.6g}: the trajectory left the law's domain: "
                f"{why or 'the law is undefined'} at state {_show(s.tolist())}; start closer to "
                "hover (the initial state X0), end the time span T before it, or choose a controller defined "
                "there (pvtol.simulate reports such a trajectory as status left_domain)"
            )
        out = (u, ds[N_STATES:])
        self._last = (key, out)
        return out


def controller_system(controller="paper", *, name: str | None = None, **options):
    """A pvtol controller as a ``control.NonlinearIOSystem`` from the plant states to (u1, u2).

    Inputs x, y, theta, x_dot, y_dot, theta_dot; outputs u1, u2. A static law has no states; a
    controller with its own states has them (``Controller.own_state_names``, e.g. xi, xi_dot) and
    their derivatives as its update; their initial values are ``controller.initial_states`` (see
    `initial_state`). Evaluated outside the law's domain (e.g. |theta| >= pi/2 for ``paper``) the
    system raises PvtolInputError, naming t and the reason.

    Parameters
    ----------
    controller : str or Controller
        A name of ``pvtol.controllers.available()`` or a Controller object.
    name : str, optional
        The system's name (default: the controller's name).
    **options
        The options of the named controller's constructor, e.g. ``model=pvtol.Params(eps=0.3)``.

    Returns
    -------
    control.NonlinearIOSystem
        The controller.

    Raises
    ------
    PvtolInputError
        For an unknown controller or option, or an invalid name.
    ImportError
        When python-control is not installed (``pip install "pvtol[control]"``).
    """
    ct = _control()
    ctrl = make(controller, **options)
    name = _name(name, ctrl.name)
    block = _LawBlock(ctrl)
    common = dict(inputs=list(STATE_NAMES), outputs=list(INPUT_NAMES), name=name)
    if ctrl.n_states == 0:
        return ct.nlsys(None, lambda t, x, u, p: block(t, x, u)[0], **common)
    return ct.nlsys(
        lambda t, x, u, p: block(t, x, u)[1],
        lambda t, x, u, p: block(t, x, u)[0],
        states=list(ctrl.own_state_names),
        **common,
    )


def saturation_system(u_min=None, u_max=None, *, name: str = SATURATION_NAME):
    """The actuator limits of ``simulate`` as a stateless ``nlsys``.

    Inputs u1_cmd, u2_cmd (the controller's output), outputs u1, u2 = clip(u_cmd, u_min, u_max).

    Parameters
    ----------
    u_min, u_max : array_like, optional
        The lower and upper limits on (u1, u2); None or ±inf: no limit.
    name : str
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        The saturation block.

    Raises
    ------
    PvtolInputError
        For limits that are not numbers or not ordered, or an invalid name.
    ImportError
        When python-control is not installed (``pip install "pvtol[control]"``).
    """
    ct = _control()
    lo, hi = _bounds(u_min, u_max)
    lo, hi = lo.copy(), hi.copy()
    return ct.nlsys(
        None,
        lambda t, x, u, p: np.minimum(np.maximum(np.asarray(u, dtype=float), lo), hi),
        inputs=[f"{n}_cmd" for n in INPUT_NAMES],
        outputs=list(INPUT_NAMES),
        name=_name(name, SATURATION_NAME),
    )


def closed_loop_system(
    controller="paper", params: Params = Params(), *, u_min=None, u_max=None, name: str = CLOSED_LOOP_NAME, **options
):
    """The closed loop of `controller_system` and `plant_system`, by ``control.interconnect``.

    No inputs; states: the plant's six, then the controller's own (named as in `controller_system`);
    outputs: the plant states and the applied inputs u1, u2. Simulate it from
    ``initial_state(controller, x0)``.

    Parameters
    ----------
    controller : str or Controller
        A name of ``pvtol.controllers.available()`` or a Controller object.
    params : Params
        The true plant (overridable at simulation time, e.g. ``params={"eps": 0.3}``); the
        controller keeps its own nominal model.
    u_min, u_max : array_like, optional
        Actuator limits on (u1, u2), as in ``simulate``, inserted as a `saturation_system` block.
    name : str
        The system's name.
    **options
        The options of the named controller's constructor.

    Returns
    -------
    control.InterconnectedSystem
        The closed loop.

    Raises
    ------
    PvtolInputError
        For an unknown controller or option, invalid limits or an invalid name.
    ImportError
        When python-control is not installed (``pip install "pvtol[control]"``).
    """
    ct = _control()
    ctrl = make(controller, **options)
    plant = plant_system(params)
    law = controller_system(ctrl, name="controller")
    blocks = [plant, law]
    connections = [[f"{law.name}.{n}", f"{plant.name}.{n}"] for n in STATE_NAMES]
    applied = law.name
    if u_min is not None or u_max is not None:
        sat = saturation_system(u_min, u_max)
        blocks.append(sat)
        connections += [[f"{sat.name}.{n}_cmd", f"{law.name}.{n}"] for n in INPUT_NAMES]
        applied = sat.name
    connections += [[f"{plant.name}.{n}", f"{applied}.{n}"] for n in INPUT_NAMES]
    outlist = [f"{plant.name}.{n}" for n in STATE_NAMES] + [f"{applied}.{n}" for n in INPUT_NAMES]
    return ct.interconnect(
        blocks,
        connections=connections,
        inplist=[],
        outlist=outlist,
        outputs=list(STATE_NAMES + INPUT_NAMES),
        states=list(STATE_NAMES) + list(ctrl.own_state_names),
        name=_name(name, CLOSED_LOOP_NAME),
        params=plant.params,
    )


def initial_state(controller, x0) -> np.ndarray:
    """The initial state of `closed_loop_system` for a plant state x0.

    Parameters
    ----------
    controller : str or Controller
        A name (default options) or the Controller object the loop was built with.
    x0 : array_like
        The plant state, of shape (6,).

    Returns
    -------
    ndarray
        x0 followed by the controller's initial own states (as ``simulate`` starts them).

    Raises
    ------
    PvtolInputError
        For an unknown controller, an x0 that is not 6 finite numbers or outside the law's domain.
    """
    ctrl = make(controller)
    x0 = finite_array("x0", x0, last=N_STATES, ndim=(1,))
    why = ctrl.domain_error(x0[None])
    if why:
        raise PvtolInputError(f"x0: {why}")
    return np.concatenate([x0, ctrl.initial_states(x0[None])[0]])


def lqr_controller(K, *, model: Params = Params(), target=(0.0, 0.0)) -> LQRController:
    """The LQR law around hover with a given gain K: u = (g, 0) − K (s − s*), s* the hover state at `target`.

    A pvtol controller (``pvtol.controllers.LQRController.from_gain``): simulate it with
    ``pvtol.simulate(..., controller=...)`` or export it with `controller_system`.

    Parameters
    ----------
    K : array_like
        The gain, 2 × 6 (e.g. from ``control.lqr`` on `pvtol.model.linearize`).
    model : Params
        The nominal model; K must stabilize its hover linearization.
    target : tuple of float
        The hover point (x*, y*).

    Returns
    -------
    LQRController
        The controller.

    Raises
    ------
    PvtolInputError
        For a K that is not a finite 2 × 6 matrix or does not stabilize the nominal linearization,
        an invalid model or target.
    """
    return LQRController.from_gain(K, model=model, target=target)


def to_timeresponse(result: SimulationResult, *, controller_state_names=None):
    """A simulation result as ``control.TimeResponseData`` in (signal, time) layout.

    outputs: the plant states (x, y, theta, x_dot, y_dot, theta_dot), (6, M); states: the plant
    states and then the controller's own, (6 + n_c, M); inputs: the applied (u1, u2), (2, M) (so it
    reads as the response of `plant_system` to the inputs the loop applied). A batch of N
    trajectories is a multi-trace response: (signal, N, M), traces named trajectory 0, 1, ….
    ``params``: the plant (eps, gravity). ``success``: every trajectory finished or converged;
    ``message``: the status counts. Samples after a trajectory ended are NaN, as in the result.

    Parameters
    ----------
    result : SimulationResult
        The result to convert.
    controller_state_names : list of str, optional
        The names of the controller's own states (n_c of them); default the controller's own.

    Returns
    -------
    control.TimeResponseData
        The response.

    Raises
    ------
    PvtolInputError
        For a result that is not a `pvtol.SimulationResult`, or controller_state_names that are not
        n_c non-empty strings.
    ImportError
        When python-control is not installed (``pip install "pvtol[control]"``).
    """
    ct = _control()
    if not isinstance(result, SimulationResult):
        raise PvtolInputError(f"result must be a pvtol.SimulationResult, got {type(result).__name__}")
    nc = result.states_all.shape[-1] - N_STATES
    given = controller_state_names
    own = _own_names(result, nc) if given is None else list(given) if isinstance(given, (list, tuple)) else None
    if own is None or len(own) != nc or not all(isinstance(s, str) and s for s in own):
        raise PvtolInputError(
            f"controller_state_names must be {nc} strings (the result has {nc} controller "
            f"states), got {_show(controller_state_names)}"
        )
    states = np.moveaxis(result.states_all, -1, 0)  # (6 + nc, N, M)
    inputs = np.moveaxis(result.inputs_all, -1, 0)  # (2, N, M)
    if result.single:
        states, inputs = states[:, 0], inputs[:, 0]
    ok = bool(np.all(np.isin(result.status_codes, (Status.FINISHED, Status.CONVERGED))))
    counts = ", ".join(f"{k} {v}" for k, v in result.status_counts().items() if v)
    plant = {k: result.plant[:, j].copy() for j, k in enumerate(_PARAM_NAMES[: result.plant.shape[1]])}
    if result.single:
        plant = {k: float(v[0]) for k, v in plant.items()}
    ctrl = result.meta.get("controller", {})
    sysname = f"pvtol ({ctrl.get('name')})" if isinstance(ctrl, dict) and ctrl.get("name") else "pvtol"
    return ct.TimeResponseData(
        result.t.copy(),
        states[:N_STATES].copy(),
        states.copy(),
        inputs.copy(),
        output_labels=list(STATE_NAMES),
        state_labels=list(STATE_NAMES) + own,
        input_labels=list(INPUT_NAMES),
        multi_trace=not result.single,
        trace_labels=None if result.single else [f"trajectory {i}" for i in range(len(result))],
        sysname=sysname,
        title=f"pvtol.simulate: {sysname}",
        params=plant,
        success=ok,
        message=counts,
        plot_inputs=True,
    )


def _own_names(result: SimulationResult, nc: int) -> list[str]:
    """The controller's own state names, from the controller recorded in the result."""
    from ..controllers import REGISTRY

    ctrl = result.meta.get("controller")
    name = ctrl.get("name") if isinstance(ctrl, dict) else None
    cls = REGISTRY.get(name) if isinstance(name, str) else None
    names = getattr(cls, "own_state_names", None)
    if isinstance(names, tuple) and len(names) == nc:
        return list(names)
    return [f"c{i}" for i in range(nc)]
