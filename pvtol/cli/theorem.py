"""`pvtol theorem`: Theorem 1 of the paper on N Sobol initial states (ε = 0)."""

from __future__ import annotations

import csv
import io

from ._common import (
    RUN_VALUE_OPTIONS,
    add_run_options,
    add_simulation_options,
    nonnegative_int,
    positive,
    positive_int,
    run_options,
    seed,
    simulation_flags,
    simulation_options,
    write_text,
    wrote,
)

#: the option groups whose fields are flags of this command (the theorem sets eps = 0 itself)
GROUPS = ("integration", "outcomes")
#: help texts of group fields that say more here
HELP = {
    "converge_tol": "converged once |state| < TOL (default: %(default)s)",
    "diverge_bound": "diverged once |state| > B (default: %(default)s; transients from near the edge legitimately "
    "reach ~1e11)",
}
VALUE_OPTIONS = ("--n", "--box", "--seed", "--t-final", "--n-check", *simulation_flags(GROUPS), *RUN_VALUE_OPTIONS)


FILES = {
    "summary.json": "counts, fractions, re-check, percentiles, peak growth, independent check; the run record",
    "report.md": "this report",
    "theorem.npz": "x0 (N, 6), outcome (N,) codes into outcome_names, and the per-trajectory metrics",
    "counterexamples.csv": "initial states that did not converge after the re-check (x0 and outcome)",
    "candidates.csv": "initial states that did not converge in the first pass, with the re-check's outcome",
    "peak_growth.png": "peak |u1|, |u2| against delta = pi/2 - |theta0|",
}


def add_parser(sub) -> None:
    from ..analysis.theorem import DEFAULT_BOX, DEFAULTS, box_text

    p = sub.add_parser(
        "theorem",
        allow_abbrev=False,
        help="test Theorem 1 (convergence from every |theta0| < pi/2) at scale",
        description="Simulate the eps = 0 closed loop from N scrambled-Sobol initial states in a box, classify "
        "each (converged, diverged, left_domain, undecided), re-check non-converged ones at rtol 1e-12, "
        "write counterexamples.csv, percentiles of the peak inputs and settling time, the growth of "
        "the peaks as theta0 -> +-pi/2, and an independent check against the closed-form linear "
        "time-varying x equation of section 4.",
    )
    p.add_argument(
        "--n",
        type=positive_int,
        default=DEFAULTS["n"],
        metavar="N",
        help="number of initial states (default: %(default)s)",
    )
    p.add_argument(
        "--box",
        metavar="NAME=LO:HI,...",
        help="change ranges of the box, names x,y,theta,x_dot,y_dot,theta_dot, |theta| < pi/2 "
        f"(default: {box_text(DEFAULT_BOX)})",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=DEFAULTS["seed"],
        metavar="S",
        help="seed of the scrambled Sobol sequence (default: %(default)s)",
    )
    p.add_argument(
        "--t-final",
        type=positive,
        default=DEFAULTS["t_final"],
        metavar="T",
        help="horizon in s; not converged by then = undecided (default: %(default)s)",
    )
    # the simulation's flags: every field of these groups (pvtol.simulation.options), theorem's defaults
    add_simulation_options(p, GROUPS, defaults=DEFAULTS, help=HELP)
    p.add_argument(
        "--n-check",
        type=nonnegative_int,
        default=DEFAULTS["n_check"],
        metavar="M",
        help="states of the independent LTV check (the first M, plus the "
        f"{DEFAULTS['n_check_edge']} closest to the edge; 0: none; default: %(default)s)",
    )
    add_run_options(p, "theorem", DEFAULTS["chunk_size"])
    p.set_defaults(run=run)


def _csv(rows, header) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def run(args) -> int:
    import time

    import numpy as np

    from ..analysis._stream import release, write_npz
    from ..analysis.runner import OUTCOMES
    from ..analysis.theorem import CSV_COLUMNS, parse_box, run_theorem
    from ..viz.plots import save_figure
    from ..viz.theorem import plot_peak_growth

    box = parse_box(args.box) if args.box is not None else None
    opts = run_options(args)
    out = opts["folder"]
    t0 = time.perf_counter()
    res = run_theorem(
        args.n,
        box=box,
        seed=args.seed,
        t_final=args.t_final,
        chunk_size=args.chunk_size,
        n_check=args.n_check,
        **simulation_options(args, GROUPS),
        **opts,
    )
    res.summary["wall_time_s"] = time.perf_counter() - t0
    s = res.summary
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(out, args, s, units=UNITS, files=FILES))
    # written a block at a time: a streamed run's arrays are memory maps, maybe larger than memory
    wrote(
        write_npz(
            out / "theorem.npz", {"x0": res.x0, "outcome": res.outcome, "outcome_names": np.array(OUTCOMES), **res.data}
        )
    )
    rows = [
        [*map(repr, map(float, x)), OUTCOMES[int(o)]] for x, o in zip(res.counterexamples, res.counterexample_outcomes)
    ]
    wrote(write_text(out / "counterexamples.csv", _csv(rows, CSV_COLUMNS)))
    cand = [
        [*map(repr, map(float, x)), OUTCOMES[int(o)], OUTCOMES[int(r)] if r >= 0 else "not_rechecked"]
        for x, o, r in zip(res.candidates, res.candidate_outcomes, res.recheck_outcomes)
    ]
    wrote(write_text(out / "candidates.csv", _csv(cand, CSV_COLUMNS + ("recheck_outcome",))))
    wrote(
        save_figure(
            plot_peak_growth(res.x0[:, 2], res.data["peak_u1"], res.data["peak_u2"], s["peak_growth"]),
            out / "peak_growth.png",
            close=True,
        )
    )  # a subset of at most 20,000 points
    release(res.x0, res.data["peak_u1"], res.data["peak_u2"])
    wrote(write_report(out, args, res.report(), files=FILES))
    print(res.summary_text(), flush=True)
    return 0
