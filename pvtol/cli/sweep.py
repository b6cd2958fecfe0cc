"""`pvtol sweep PARAM`: one parameter over a grid, the paper's example and a Sobol sample."""

from __future__ import annotations

import math

from .. import PvtolInputError
from ._common import (
    RUN_VALUE_OPTIONS,
    add_run_options,
    add_simulation_options,
    controller_names,
    finite,
    named,
    nonnegative,
    nonnegative_int,
    numbers,
    positive,
    run_options,
    seed,
    simulation_flags,
    simulation_options,
    wrote,
)

#: the option groups whose fields are flags of this command (the plant, the sampling and the limits are
#: the sweep's own flags, --eps, --hold, --u1-min, ...: its Setup)
GROUPS = ("integration",)
VALUE_OPTIONS = (
    "--from",
    "--to",
    "--step",
    "--x0",
    "--n-sample",
    "--eps",
    "--t-final",
    "--controller",
    "--hold",
    "--u1-min",
    "--u1-max",
    "--u2-max",
    "--converge-tol",
    "--seed",
    "--edge-tol",
    "--dense-step",
    *simulation_flags(GROUPS),
) + RUN_VALUE_OPTIONS


FILES = {
    "summary.json": "param, its meaning and nominal value, the settings, the edges, one row per value; the run record",
    "report.md": "this report",
    "sweep.npz": "the per-value arrays of the example and the sample",
    "sweep.png": "the outcomes, settling times and input peaks against the parameter",
}


def _param_names():
    from ..analysis.sweep import PARAMS

    return list(PARAMS)


def add_parser(sub) -> None:
    from ..analysis import sweep as S

    p = sub.add_parser(
        "sweep",
        allow_abbrev=False,
        help="sweep one parameter: convergence, settling, input peaks",
        description="For each value of PARAM (the rest at the options' values): the paper's example "
        "and a Sobol sample of initial states in the box x, y in [-5, 5], theta in "
        "[-pi/3, pi/3], xdot, ydot in [-3, 3], thetadot in [-1, 1]; converged fraction, "
        "median / 95th percentile settling time, peak |u1|, min u1, peak |u2|; and the "
        "edges of the example on each side of the nominal: the first grid failure, a "
        "dense check of every value between at resolution --dense-step (the first "
        "failure from the nominal is the edge), bisection to --edge-tol, and the "
        "windows beyond it where the example converges again. Writes sweep.json, "
        "sweep.npz, sweep.png, report.md.",
    )
    p.add_argument(
        "param",
        type=named("sweep parameter", _param_names),
        metavar="PARAM",
        help=f"one of: {', '.join(_param_names())}",
    )
    p.add_argument("--from", dest="start", type=finite, required=True, metavar="A", help="first value")
    p.add_argument("--to", dest="stop", type=finite, required=True, metavar="B", help="last value")
    p.add_argument("--step", type=positive, required=True, metavar="S", help="grid spacing")
    p.add_argument(
        "--x0",
        type=numbers(6),
        default=None,
        metavar="X,Y,THETA,XDOT,YDOT,THETADOT",
        help="the example's initial state (default: the paper's 2,4,pi/3,3,1,1)",
    )
    p.add_argument(
        "--n-sample",
        type=nonnegative_int,
        default=S.DEFAULT_N_SAMPLE,
        metavar="N",
        help="Sobol initial states per value, 0 for the example only (default: %(default)s)",
    )
    p.add_argument("--eps", type=finite, default=0.0, metavar="E", help="plant eps when not swept (default: 0)")
    p.add_argument(
        "--hold",
        type=nonnegative,
        default=None,
        metavar="H",
        help=f"sampling period when not swept (default: 0, or {S.DEFAULT_SAMPLED_HOLD} for noise/delay)",
    )
    p.add_argument("--u1-min", type=finite, default=-math.inf, metavar="U", help="thrust lower bound when not swept")
    p.add_argument("--u1-max", type=finite, default=math.inf, metavar="U", help="thrust upper bound when not swept")
    p.add_argument("--u2-max", type=positive, default=math.inf, metavar="U", help="bound on |u2| when not swept")
    p.add_argument(
        "--t-final",
        type=positive,
        default=S.DEFAULT_T_FINAL,
        metavar="T",
        help="horizon; not converged by then = undecided (default: %(default)s)",
    )
    p.add_argument(
        "--converge-tol",
        type=positive,
        default=S.DEFAULT_CONVERGE_TOL,
        metavar="TOL",
        help=f"converged once ||state|| < TOL (default: %(default)s; with noise max(TOL, {S.NOISE_BALL:g} sigma))",
    )
    p.add_argument(
        "--edge-tol",
        type=positive,
        default=S.DEFAULT_EDGE_TOL,
        metavar="TOL",
        help="bisection tolerance of the edges (default: %(default)s)",
    )
    p.add_argument(
        "--dense-step",
        type=positive,
        default=None,
        metavar="D",
        help=f"resolution of the dense check below each edge (default: the grid step / {S.DENSE_PER_STEP})",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=S.DEFAULT_SEED,
        metavar="N",
        help="seed of the Sobol scrambling and of the noise (default: %(default)s)",
    )
    p.add_argument(
        "--controller",
        type=named("controller", controller_names),
        default="paper",
        metavar="NAME",
        help=f"controller: {', '.join(controller_names())} (default: paper)",
    )
    add_simulation_options(p, GROUPS)  # every field of the groups (pvtol.simulation.options)
    add_run_options(p, default_out="sweep", chunk_size=512)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..analysis import sweep as S
    from ..analysis.reproduce import PAPER_X0
    from ..analysis.runner import write_npz
    from ..viz import save_figure
    from ..viz.robustness import plot_sweep

    values = S.grid_values(args.start, args.stop, args.step)
    setup = S.Setup(
        eps=args.eps, hold=args.hold, u1_min=args.u1_min, u1_max=args.u1_max, u2_max=args.u2_max, noise_seed=args.seed
    )
    try:
        setup.check(where="options")
    except PvtolInputError as exc:
        raise PvtolInputError(f"--u1-min/--u1-max/--hold: {exc}") from None
    values = S.check_values(args.param, values, setup)
    dense_step = S.dense_step_for(values, args.dense_step)
    x0 = PAPER_X0 if args.x0 is None else args.x0
    from ..controllers import make

    why = make(args.controller).domain_error(__import__("numpy").array([x0]))
    if why:
        raise PvtolInputError(f"--x0: {why}")
    opts = run_options(args)
    res = S.sweep(
        args.param,
        values,
        setup=setup,
        controller=args.controller,
        x0=x0,
        n_sample=args.n_sample,
        seed=args.seed,
        t_final=args.t_final,
        converge_tol=args.converge_tol,
        edge_tol=args.edge_tol,
        dense_step=dense_step,
        chunk_size=args.chunk_size,
        **simulation_options(args, GROUPS),
        **opts,
    )
    out = opts["folder"]
    print(res.summary_text(), flush=True)
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(out, args, res.to_dict(), units={**UNITS, "value": S.PARAMS[args.param].meaning}, files=FILES))
    wrote(write_npz(out / "sweep.npz", res.arrays()))
    wrote(save_figure(plot_sweep(res), out / "sweep.png", close=True))
    wrote(write_report(out, args, res.report(step=args.step, controller=args.controller), files=FILES))
    return 0
