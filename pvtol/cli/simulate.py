"""`pvtol simulate`: one closed-loop run, a summary line, the trajectory and a plot."""

from __future__ import annotations

from .. import PvtolInputError
from ._common import (check_file, controller_names, finite, method_names, named, nonnegative, numbers, path, positive,
                      wrote)

VALUE_OPTIONS = ("--x0", "--gains", "--eps", "--model-eps", "--t-final", "--rtol", "--atol", "--dt-out", "--dt", "--out", "--plot",
                 "--controller", "--method")


def add_parser(sub) -> None:
    from ..simulation import DEFAULTS

    sim = sub.add_parser("simulate", allow_abbrev=False, help="simulate one closed-loop trajectory",
                         description="Simulate the closed loop from one initial state; print a one-line "
                                     "summary, optionally write the trajectory and a plot.")
    sim.add_argument("--x0", type=numbers(6), required=True, metavar="X,Y,THETA,XDOT,YDOT,THETADOT",
                     help="initial state; |THETA| < pi/2 for the paper law (write --x0=-1,... for a "
                          "negative first value if your shell needs it)")
    sim.add_argument("--eps", type=finite, default=0.0, metavar="E", help="the plant's eps (default: 0)")
    sim.add_argument("--model-eps", type=finite, default=0.0, metavar="E",
                     help="the controller's nominal eps, for the laws that use it (paper-eps, lqr, flatness, "
                          "olfati-saber; the paper law ignores it) (default: 0)")
    sim.add_argument("--t-final", type=positive, default=20.0, metavar="T", help="horizon (default: 20)")
    sim.add_argument("--controller", type=named("controller", controller_names), default="paper",
                     metavar="NAME", help=f"controller: {', '.join(controller_names())} (default: paper)")
    sim.add_argument("--gains", type=numbers(6), metavar="AY,BY,AX,BX,ANU,BNU",
                     help="paper law: s^2 + a s + b for the y loop, the x loop and nu1 (default: 2,1,2,1,2,1)")
    sim.add_argument("--method", type=named("method", method_names), default=DEFAULTS["method"],
                     metavar="NAME", help=f"integrator: {', '.join(method_names())} (default: %(default)s)")
    sim.add_argument("--rtol", type=positive, default=DEFAULTS["rtol"], metavar="R",
                     help="relative tolerance, adaptive methods (default: %(default)s)")
    sim.add_argument("--atol", type=nonnegative, default=DEFAULTS["atol"], metavar="A",
                     help="absolute tolerance, adaptive methods (default: %(default)s)")
    sim.add_argument("--dt", type=positive, default=None, metavar="H",
                     help=f"fixed step of rk4 (default: {DEFAULTS['rk4_dt']})")
    sim.add_argument("--dt-out", type=positive, default=0.01, metavar="DT",
                     help="spacing of the output grid (default: %(default)s)")
    sim.add_argument("--out", type=path, metavar="FILE",
                     help="write the trajectory: FILE.csv (table) or FILE.npz (full result)")
    sim.add_argument("--plot", type=path, metavar="FILE",
                     help="write Fig. 3-style plot of states and inputs (.png, .pdf, .svg)")
    sim.set_defaults(run=run)


def run(args) -> int:
    import pvtol
    from ..simulation import output_grid
    from ..controllers import make

    out = check_file("--out", args.out, (".csv", ".npz")) if args.out is not None else None
    plot = None
    if args.plot is not None:
        from ..viz import FIGURE_FORMATS

        plot = check_file("--plot", args.plot, FIGURE_FORMATS)
    from ..integrators import METHODS

    if args.dt is not None and METHODS[args.method].adaptive:
        raise PvtolInputError(f"--dt: is the fixed step of --method rk4; --method {args.method} is adaptive: "
                              "set --rtol/--atol instead, or use --method rk4")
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
    if args.model_eps:  # the controller's nominal ε (paper-eps, lqr, flatness, olfati-saber use it)
        from dataclasses import replace

        from ..model import Params

        ctrl = replace(ctrl, model=Params(eps=args.model_eps, gravity=ctrl.model.gravity))
    import numpy as np

    why = ctrl.domain_error(np.array([args.x0]))
    if why:
        raise PvtolInputError(f"--x0: {why}")
    grid = output_grid(args.t_final, args.dt_out)
    res = pvtol.simulate(args.x0, args.t_final, eps=args.eps, controller=ctrl, method=args.method, rtol=args.rtol,
                         atol=args.atol, dt=args.dt, t_eval=grid)
    print(res.summary(), flush=True)
    if out is not None:
        wrote(res.to_csv(out) if out.suffix.lower() == ".csv" else res.save(out))
    if plot is not None:
        from ..viz import plot_states_and_inputs, save_figure
        from ..viz._labels import equals

        title = f"PVTOL, {ctrl.name} law, {equals('eps', args.eps)}, $x_0$ = ({', '.join(f'{v:g}' for v in args.x0)})"
        wrote(save_figure(plot_states_and_inputs(res, title=title), plot, close=True))
    return 0
