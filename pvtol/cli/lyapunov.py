"""`pvtol lyapunov`: the Lyapunov argument of the paper's section 4, along sampled trajectories."""

from __future__ import annotations

from ._common import (
    RUN_VALUE_OPTIONS,
    add_run_options,
    add_simulation_options,
    positive,
    positive_int,
    run_options,
    seed,
    simulation_flags,
    simulation_options,
    wrote,
)

#: the option groups whose fields are flags of this command (the check sets eps = 0 and the output times)
GROUPS = ("integration",)
VALUE_OPTIONS = ("--n", "--box", "--seed", "--t-final", "--dt-out", *simulation_flags(GROUPS), *RUN_VALUE_OPTIONS)


FILES = {
    "summary.json": "P, the threshold, T percentiles, V-dot after T, violations, the example; the run record",
    "report.md": "this report",
    "lyapunov.npz": "x0 (N, 6) and the per-trajectory data; example_t, example_V, example_vdot, example_r2 "
    "along the paper's example",
    "lyapunov_example.png": "V(t) and V-dot(t) along the paper's example",
}


def add_parser(sub) -> None:
    from ..analysis.lyapunov import DEFAULTS

    p = sub.add_parser(
        "lyapunov",
        allow_abbrev=False,
        help="check V-dot <= 0 after |r2| < 1/10 (section 4) on sampled trajectories",
        description="Evaluate V = z'Pz + 2 int_t^inf r3^2 (A'P + PA = -2I) and V-dot = 2 z'P z-dot - 2 r3^2 along "
        "eps = 0 trajectories from N scrambled-Sobol states (the theorem box by default); find T after "
        "which |r2| < 1/10 for good and report max V-dot over t >= T and every violation; plot V, V-dot "
        "for the paper's example.",
    )
    p.add_argument(
        "--n",
        type=positive_int,
        default=DEFAULTS["n"],
        metavar="N",
        help="number of initial states (default: %(default)s)",
    )
    p.add_argument("--box", metavar="NAME=LO:HI,...", help="change ranges of the box (as in pvtol theorem)")
    p.add_argument("--seed", type=seed, default=DEFAULTS["seed"], metavar="S", help="Sobol seed (default: %(default)s)")
    p.add_argument(
        "--t-final", type=positive, default=DEFAULTS["t_final"], metavar="T", help="horizon in s (default: %(default)s)"
    )
    p.add_argument(
        "--dt-out",
        type=positive,
        default=DEFAULTS["dt_out"],
        metavar="DT",
        help="output grid on which V-dot is checked (default: %(default)s)",
    )
    # the simulation's flags: every field of these groups (pvtol.simulation.options), the check's defaults
    add_simulation_options(p, GROUPS, defaults=DEFAULTS)
    add_run_options(p, "lyapunov", DEFAULTS["chunk_size"])
    p.set_defaults(run=run)


def run(args) -> int:
    import time

    from ..analysis.lyapunov import run_lyapunov
    from ..analysis.runner import write_npz
    from ..analysis.theorem import parse_box
    from ..viz.plots import save_figure
    from ..viz.theorem import plot_lyapunov

    box = parse_box(args.box) if args.box is not None else None
    opts = run_options(args)
    out = opts["folder"]
    t0 = time.perf_counter()
    res = run_lyapunov(
        args.n,
        box=box,
        seed=args.seed,
        t_final=args.t_final,
        dt_out=args.dt_out,
        chunk_size=args.chunk_size,
        **simulation_options(args, GROUPS),
        **opts,
    )
    s = res["summary"]
    s["wall_time_s"] = time.perf_counter() - t0
    ex = res["example"]
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(out, args, s, units=UNITS, files=FILES))
    wrote(
        write_npz(
            out / "lyapunov.npz",
            {
                "x0": res["x0"],
                **res["data"],
                "example_t": ex["t"],
                "example_V": ex["V"][0],
                "example_vdot": ex["vdot"][0],
                "example_r2": ex["r2"][0],
            },
        )
    )
    wrote(
        save_figure(
            plot_lyapunov(ex["t"], ex["V"][0], ex["vdot"][0], float(ex["T"][0])),
            out / "lyapunov_example.png",
            close=True,
        )
    )
    wrote(write_report(out, args, res.report(), files=FILES))
    print(res.summary_text(), flush=True)
    return 0
