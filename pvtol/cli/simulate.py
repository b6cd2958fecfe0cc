"""`pvtol simulate`: one closed-loop run, a summary line, the trajectory and a plot."""

from __future__ import annotations

import math

from .. import PvtolInputError
from ._common import (
    ALL_GROUPS,
    add_simulation_options,
    check_file,
    controller_names,
    finite,
    named,
    nonnegative,
    numbers,
    path,
    positive,
    simulation_flags,
    simulation_options,
    wrote,
)

#: the help of the group fields whose flag reads another unit or is refused with --aircraft
SI_HELP = {
    "eps": "the plant's eps (default: 0; with --aircraft: the aircraft's, and --eps is refused)",
    "gravity": "the plant's gravity g; the controller keeps its nominal g = 1 (default: 1; with --aircraft: refused, "
    "the aircraft's g is used)",
    "drag": "the plant's linear drag d: x'' gets -d x', y'' gets -d y' (default: 0, the paper's model; with "
    "--aircraft: refused, the aircraft's c is used)",
    "dt": "fixed step of rk4 (default: 0.001; with --aircraft in seconds)",
    "first_step": "initial step of the adaptive methods (default: chosen automatically; with --aircraft in seconds)",
    "hold": "sample-and-hold period (zero-order hold, first sample at t = 0); 0: continuous feedback (default: 0; "
    "with --aircraft in seconds)",
    "u_min": "lower bounds on (u1, u2), applied to the controller's output, e.g. 0,-inf for thrust >= 0 (default: "
    "none; with --aircraft in N and N m)",
    "u_max": "upper bounds on (u1, u2), e.g. 4,inf (default: none; with --aircraft in N and N m)",
    "noise": "standard deviation of Gaussian noise on the state the controller reads at each sample: one number for "
    "all six states or six; needs --hold (default: 0; with --aircraft in SI state units)",
    "delay": "input delay: the input computed at sample t_k is applied from t_k + TAU, the hover input before the "
    "first arrives; needs --hold (default: 0; with --aircraft in seconds)",
}

VALUE_OPTIONS = (
    "--x0",
    "--gains",
    "--model-eps",
    "--t-final",
    "--dt-out",
    "--out",
    "--plot",
    "--controller",
    "--aircraft",
    "--lateral-per-thrust",
    "--target",
    *simulation_flags(ALL_GROUPS),
)

#: the arguments of pvtol.simulate whose flag is not "--" + the name with "-" for "_"
FLAG_OF = {"t_eval": "--dt-out", "interpolate": "--exact-outputs"}


def add_parser(sub) -> None:
    sim = sub.add_parser(
        "simulate",
        allow_abbrev=False,
        help="simulate one closed-loop trajectory",
        description="Simulate the closed loop from one initial state; print a one-line "
        "summary, optionally write the trajectory and a plot.",
    )
    sim.add_argument(
        "--x0",
        type=numbers(6),
        required=True,
        metavar="X,Y,THETA,XDOT,YDOT,THETADOT",
        help="initial state, numbers or multiples of pi (2,4,pi/3,3,1,1); |THETA| < pi/2 for the "
        "paper law (write --x0=-1,... for a negative first value if your shell needs it); with "
        "--aircraft in SI: m, m, rad, m/s, m/s, rad/s",
    )
    sim.add_argument(
        "--aircraft",
        metavar="SPEC",
        help="a physical aircraft, SI units: a preset (" + ", ".join(_presets()) + ") or "
        "m=KG,J=KG_M2,r=M[,g=M_S2][,c=N_S_M][,L=M] (L: the length unit, default 1 m). The "
        "plant's eps and drag come from it, --x0, --t-final, --dt-out and --dt are read in SI, "
        "and the printed line and --out are in SI",
    )
    sim.add_argument(
        "--model-eps",
        type=finite,
        default=None,
        metavar="E",
        help="the controller's nominal eps, for the laws that use it (paper-eps, lqr, flatness, "
        "olfati-saber; the paper law ignores it) (default: 0; with --aircraft: the aircraft's)",
    )
    sim.add_argument(
        "--lateral-per-thrust",
        type=nonnegative,
        default=None,
        metavar="R",
        help="with --aircraft: limit the lateral force by the thrust, |F1| <= R F2 (python-control's "
        "ducted fan: 0.1); the same limit as --u2-per-u1 R/eps",
    )
    sim.add_argument(
        "--t-final", type=positive, default=20.0, metavar="T", help="horizon (default: 20; with --aircraft in seconds)"
    )
    sim.add_argument(
        "--controller",
        type=named("controller", controller_names),
        default="paper",
        metavar="NAME",
        help=f"controller: {', '.join(controller_names())} (default: paper)",
    )
    sim.add_argument(
        "--gains",
        type=numbers(6),
        metavar="AY,BY,AX,BX,ANU,BNU",
        help="paper law: s^2 + a s + b for the y loop, the x loop and nu1 (default: 2,1,2,1,2,1)",
    )
    sim.add_argument(
        "--dt-out",
        type=positive,
        default=0.01,
        metavar="DT",
        help="spacing of the output grid (default: %(default)s; with --aircraft in seconds)",
    )
    sim.add_argument(
        "--target",
        type=numbers(2),
        default=None,
        metavar="X,Y",
        help="the controller's hover point (x*, y*) (default: 0,0; with --aircraft in m)",
    )
    sim.add_argument(
        "--out",
        type=path,
        metavar="FILE",
        help="write the trajectory: FILE.csv (table) or FILE.npz (full result); with --aircraft "
        "the CSV is in SI (units in its header) and the NPZ adds the SI arrays",
    )
    sim.add_argument(
        "--plot", type=path, metavar="FILE", help="write Fig. 3-style plot of states and inputs (.png, .pdf, .svg)"
    )
    # every field of the option groups (pvtol.simulation.options), read in SI units with --aircraft
    add_simulation_options(sim, defaults={"eps": None, "gravity": None, "drag": None, "noise": None}, help=SI_HELP)
    sim.set_defaults(run=run)


def run(args) -> int:
    import pvtol

    from ..controllers import make
    from ..simulation import output_grid

    out = check_file("--out", args.out, (".csv", ".npz")) if args.out is not None else None
    plot = None
    if args.plot is not None:
        from ..viz import FIGURE_FORMATS

        plot = check_file("--plot", args.plot, FIGURE_FORMATS)
    from ..integrators import METHODS

    if args.dt is not None and METHODS[args.method].adaptive:
        raise PvtolInputError(
            f"--dt: is the fixed step of --method rk4; --method {args.method} is adaptive: "
            "set --rtol/--atol instead, or use --method rk4"
        )
    lo = (-math.inf, -math.inf) if args.u_min is None else args.u_min
    hi = (math.inf, math.inf) if args.u_max is None else args.u_max
    if any(a >= b for a, b in zip(lo, hi)):
        raise PvtolInputError(
            f"--u-min/--u-max: the lower bound must be below the upper one for each input, got "
            f"--u-min {','.join(f'{v:g}' for v in lo)} and --u-max {','.join(f'{v:g}' for v in hi)}"
        )
    if args.hold == 0 and (args.delay > 0 or (args.noise is not None and any(args.noise))):
        which = "--delay" if args.delay > 0 else "--noise"
        raise PvtolInputError(
            f"{which}: acts on a sampled controller: give --hold > 0 (the sampling period), e.g. --hold 0.01"
        )
    options = {}
    if args.gains is not None:
        if args.controller != "paper":
            raise PvtolInputError(f"--gains: controller {args.controller!r} takes no gains; only 'paper' does")
        g = args.gains
        options["gains"] = {"y": g[0:2], "x": g[2:4], "nu": g[4:6]}
    try:
        ctrl = make(args.controller, **options)
    except PvtolInputError as exc:
        raise PvtolInputError(f"--gains: {exc}" if options else str(exc)) from None
    aircraft = _aircraft(args)
    if args.target is not None:
        from dataclasses import replace

        target = args.target if aircraft is None else tuple(aircraft.state_from_si([*args.target, 0, 0, 0, 0])[:2])
        try:
            ctrl = replace(ctrl, target=tuple(float(v) for v in target))
        except PvtolInputError as exc:
            raise PvtolInputError(f"--target: {exc}") from None
    model_eps = args.model_eps if args.model_eps is not None else (aircraft.eps if aircraft else 0.0)
    if model_eps:  # the controller's nominal ε (paper-eps, lqr, flatness, olfati-saber use it)
        from dataclasses import replace

        from ..model import Params

        ctrl = replace(ctrl, model=Params(eps=model_eps, gravity=ctrl.model.gravity))
    import numpy as np

    x0 = np.array(args.x0) if aircraft is None else aircraft.state_from_si(args.x0)
    why = ctrl.domain_error(np.array([x0]))
    if why:
        raise PvtolInputError(f"--x0: {why}")
    grid = output_grid(args.t_final, args.dt_out)  # in seconds with --aircraft: the messages say what was typed
    t_final, dt = args.t_final, args.dt
    plant = {
        "eps": 0.0 if args.eps is None else args.eps,
        "gravity": 1.0 if args.gravity is None else args.gravity,
        "drag": 0.0 if args.drag is None else args.drag,
    }
    times = {"hold": args.hold, "delay": args.delay, "first_step": args.first_step}
    limits = {"u_min": args.u_min, "u_max": args.u_max, "noise": 0.0 if args.noise is None else args.noise}
    if aircraft is not None:
        t_final, grid = aircraft.time_from_si(t_final), aircraft.time_from_si(grid)
        dt = None if dt is None else aircraft.time_from_si(dt)
        times = {k: None if v is None else float(aircraft.time_from_si(v)) for k, v in times.items()}
        scale = {"u_min": aircraft.input_scale, "u_max": aircraft.input_scale, "noise": aircraft.state_scale}
        limits = {k: None if v is None else np.asarray(v, dtype=float) / scale[k] for k, v in limits.items()}
        plant = aircraft.plant_kwargs()
    # every group field's flag, then those read in SI units with --aircraft or resolved above
    options = {
        **simulation_options(args),
        **plant,
        "dt": dt,
        "t_eval": grid,
        "u2_per_u1": _u2_per_u1(args, aircraft),
        **times,
        **limits,
    }
    res = pvtol.simulate(x0, t_final, controller=ctrl, **options)
    if aircraft is not None:
        from dataclasses import replace

        res = replace(res, meta={**res.meta, "aircraft": aircraft.to_dict()})
    shown = res if aircraft is None else res.to_si(aircraft)
    print(shown.summary(), flush=True)
    if out is not None:
        wrote(shown.to_csv(out) if out.suffix.lower() == ".csv" else shown.save(out))
    if plot is not None:
        from ..viz import plot_states_and_inputs, save_figure
        from ..viz._labels import equals

        where = (
            f"{equals('eps', plant['eps'])}, $x_0$ = ({', '.join(f'{v:g}' for v in args.x0)})"
            if aircraft is None
            else f"aircraft {aircraft._describe()} ({equals('eps', aircraft.eps)})"
        )
        wrote(save_figure(plot_states_and_inputs(shown, title=f"PVTOL, {ctrl.name} law, {where}"), plot, close=True))
    return 0


def _presets():
    from ..model.aircraft import PRESETS  # numpy and the validators only: no numba at --help

    return list(PRESETS)


def _aircraft(args):
    """The --aircraft of the command line (None without it), its conflicts checked."""
    if args.aircraft is None:
        if args.lateral_per_thrust is not None:
            raise PvtolInputError(
                "--lateral-per-thrust: is a limit in SI forces and needs --aircraft; without one use --u2-per-u1"
            )
        return None
    for option, given in (("--eps", args.eps), ("--gravity", args.gravity), ("--drag", args.drag)):
        if given is not None:
            name = option[2:]
            raise PvtolInputError(f"{option}: the plant's {name} comes from --aircraft; give one of them, not both")
    from ..model.aircraft import Aircraft

    try:
        return Aircraft.from_spec(args.aircraft)
    except PvtolInputError as exc:
        raise PvtolInputError(f"--aircraft: {exc}") from None


def _u2_per_u1(args, aircraft):
    if args.lateral_per_thrust is None:
        return args.u2_per_u1
    if args.u2_per_u1 is not None:
        raise PvtolInputError("--lateral-per-thrust: sets the same limit as --u2-per-u1; give one of them")
    return aircraft.u2_per_u1(args.lateral_per_thrust)  # its messages name the options (main's labels)
