"""`pvtol theorem`: Theorem 1 of the paper on N Sobol initial states (ε = 0)."""

from __future__ import annotations

import csv
import io
import math

from ._common import (RUN_VALUE_OPTIONS, add_run_options, add_simulation_options, nonnegative_int, positive,
                      positive_int, run_options, seed, simulation_flags, simulation_options, write_text, wrote)

#: the option groups whose fields are flags of this command (the theorem sets eps = 0 itself)
GROUPS = ("integration", "outcomes")
#: help texts of group fields that say more here
HELP = {"converge_tol": "converged once |state| < TOL (default: %(default)s)",
        "diverge_bound": "diverged once |state| > B (default: %(default)s; transients from near the edge legitimately "
                         "reach ~1e11)"}
VALUE_OPTIONS = ("--n", "--box", "--seed", "--t-final", "--n-check", *simulation_flags(GROUPS), *RUN_VALUE_OPTIONS)


FILES = {
    "summary.json": "counts, fractions, re-check, percentiles, peak growth, independent check; the run record",
    "report.md": "this report",
    "theorem.npz": "x0 (N, 6), outcome (N,) codes into outcome_names, and the per-trajectory metrics",
    "counterexamples.csv": "initial states that did not converge after the re-check (x0 and outcome)",
    "candidates.csv": "initial states that did not converge in the first pass, with the re-check's outcome",
    "peak_growth.png": "peak |u1|, |u2| against delta = pi/2 - |theta0|",
}
DEFINITIONS = {
    "Theorem 1": "every initial state with |theta0| < pi/2 converges to hover under the paper's law (eps = 0)",
    "re-check": "the non-converged trajectories simulated again at rtol 1e-12 over a longer horizon",
    "counterexample": "a state that still does not converge after the re-check",
    "pNN": "the NN-th percentile over the trajectories (of the converged ones for the times)",
    "converge_time": "when the run stopped early (||state|| < converge_tol)",
    "max_abs_x, max_abs_x_dot": "the largest |x|, |x_dot| along the trajectory",
    "delta": "pi/2 - |theta0|, the distance of the initial angle from the law's singularity",
    "slopes": "log-log slopes of the peak inputs against delta (bin medians, maxima, all points)",
    "independent check": "x from the closed-form linear time-varying equation of section 4 (y and nu1 in closed form, "
                         "scipy DOP853 at 1e-12) against the simulation: relative and absolute disagreement",
}


def add_parser(sub) -> None:
    from ..analysis.theorem import DEFAULT_BOX, DEFAULTS, box_text

    p = sub.add_parser(
        "theorem", allow_abbrev=False, help="test Theorem 1 (convergence from every |theta0| < pi/2) at scale",
        description="Simulate the eps = 0 closed loop from N scrambled-Sobol initial states in a box, classify "
                    "each (converged, diverged, left_domain, undecided), re-check non-converged ones at rtol 1e-12, "
                    "write counterexamples.csv, percentiles of the peak inputs and settling time, the growth of "
                    "the peaks as theta0 -> +-pi/2, and an independent check against the closed-form linear "
                    "time-varying x equation of section 4.")
    p.add_argument("--n", type=positive_int, default=DEFAULTS["n"], metavar="N",
                   help="number of initial states (default: %(default)s)")
    p.add_argument("--box", metavar="NAME=LO:HI,...",
                   help="change ranges of the box, names x,y,theta,x_dot,y_dot,theta_dot, |theta| < pi/2 "
                        f"(default: {box_text(DEFAULT_BOX)})")
    p.add_argument("--seed", type=seed, default=DEFAULTS["seed"], metavar="S",
                   help="seed of the scrambled Sobol sequence (default: %(default)s)")
    p.add_argument("--t-final", type=positive, default=DEFAULTS["t_final"], metavar="T",
                   help="horizon in s; not converged by then = undecided (default: %(default)s)")
    # the simulation's flags: every field of these groups (pvtol.simulation.options), theorem's defaults
    add_simulation_options(p, GROUPS, defaults=DEFAULTS, help=HELP)
    p.add_argument("--n-check", type=nonnegative_int, default=DEFAULTS["n_check"], metavar="M",
                   help="states of the independent LTV check (the first M, plus the "
                        f"{DEFAULTS['n_check_edge']} closest to the edge; 0: none; default: %(default)s)")
    add_run_options(p, "theorem", DEFAULTS["chunk_size"])
    p.set_defaults(run=run)


def _csv(rows, header) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _g(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def report_markdown(s: dict, wall: float) -> str:
    from ..analysis.runner import OUTCOMES

    n = s["n"]
    lines = [f"# Theorem 1 at scale: {n:,} initial states, eps = 0", "",
             f"Box: {', '.join(f'{k} in [{lo:.6g}, {hi:.6g}]' for k, (lo, hi) in s['box'].items())}; "
             f"scrambled Sobol, seed {s['seed']}. Horizon {s['simulation']['t_final']:g} s, dop853 rtol "
             f"{s['simulation']['rtol']:g}, atol {s['simulation']['atol']:g}, converge_tol "
             f"{s['simulation']['converge_tol']:g}, diverge_bound {s['simulation']['diverge_bound']:g}. "
             f"Wall time {wall:.1f} s.", "", "| outcome | count | fraction | reason |", "|---|--:|--:|---|"]
    for k in OUTCOMES:
        lines.append(f"| {k} | {s['counts'][k]:,} | {s['fractions'][k]:.6g} | {s['reasons'][k]} |")
    rc = s["recheck"]
    lines += ["", f"Re-check of the {rc['n_candidates']} non-converged trajectories at rtol {rc['rtol']:g}, "
                  f"{rc['horizon_factor']:g}x the horizon: {rc['after']}. "
                  f"Candidates (diverged or left the domain in the first pass): {rc['first_pass_diverged_or_left']}; "
                  f"**counterexamples to Theorem 1 after the re-check: {s['counterexamples']}**.", "",
              "| quantity | p50 | p90 | p99 | p99.9 | max |", "|---|--:|--:|--:|--:|--:|"]
    for k in ("peak_u1", "peak_u2", "settling_time", "converge_time", "max_abs_theta", "max_abs_x",
              "max_abs_x_dot"):
        q = s["percentiles"][k]
        lines.append(f"| {k} | " + " | ".join(_g(q[c]) for c in ("p50", "p90", "p99", "p99.9", "max")) + " |")
    lines += ["", f"settling_time: when |state| fell below {s['simulation']['settle_tol']:g} for good; not settled: "
                  f"{s['not_settled']}.", "", "Peak growth as theta0 -> +-pi/2 (delta = pi/2 - |theta0|):", "",
              "| delta | count | median peak u1 | p99 | max | median peak u2 | p99 | max |",
              "|---|--:|--:|--:|--:|--:|--:|--:|"]
    pg = s["peak_growth"]
    for r in pg["bins"]:
        lines.append(f"| [{r['delta_lo']:.3g}, {r['delta_hi']:.3g}) | {r['count']:,} | {_g(r['median_u1'])} | "
                     f"{_g(r['p99_u1'])} | {_g(r['max_u1'])} | {_g(r['median_u2'])} | {_g(r['p99_u2'])} | "
                     f"{_g(r['max_u2'])} |")
    sl = pg["slopes"]
    lines += ["", f"Log-log slopes over delta <= {pg['fit_delta_max']:g} ({pg['fit_bins']} bins): peak |u1| "
                  f"median {sl['u1']['median']:.3f}, max {sl['u1']['max']:.3f}, all points {sl['u1']['all_points']:.3f}; "
                  f"peak |u2| median {sl['u2']['median']:.3f}, max {sl['u2']['max']:.3f}, all points "
                  f"{sl['u2']['all_points']:.3f}."]
    ic = s.get("independent_check")
    if ic:
        lines += ["", f"Independent check ({ic['subsample']}, {ic['n']} states; scipy DOP853 at 1e-12 on the "
                      f"closed-form LTV x equation vs the simulator at rtol {ic['rtol']:g}, times {ic['times']}): "
                      f"largest relative disagreement "
                      + ", ".join(f"{k} {v:.3g}" for k, v in ic["max_rel"].items())
                      + "; largest absolute " + ", ".join(f"{k} {v:.3g}" for k, v in ic["max_abs"].items())
                      + f"; states beyond {ic['tol']:g}: {ic['n_disagree']}."]
    return "\n".join(lines) + "\n"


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
    res = run_theorem(args.n, box=box, seed=args.seed, t_final=args.t_final, chunk_size=args.chunk_size,
                      n_check=args.n_check, **simulation_options(args, GROUPS), **opts)
    wall = time.perf_counter() - t0
    s = res.summary
    s["wall_time_s"] = wall
    from ._folder import METRICS, OUTCOMES as OUTCOME_DEFS, UNITS, simulation_settings, write_summary

    wrote(write_summary(out, args, s, units=UNITS, files=FILES))
    # written a block at a time: a streamed run's arrays are memory maps, maybe larger than memory
    wrote(write_npz(out / "theorem.npz", {"x0": res.x0, "outcome": res.outcome, "outcome_names": np.array(OUTCOMES),
                                         **res.data}))
    rows = [[*map(repr, map(float, x)), OUTCOMES[int(o)]] for x, o in zip(res.counterexamples,
                                                                          res.counterexample_outcomes)]
    wrote(write_text(out / "counterexamples.csv", _csv(rows, CSV_COLUMNS)))
    cand = [[*map(repr, map(float, x)), OUTCOMES[int(o)], OUTCOMES[int(r)] if r >= 0 else "not_rechecked"]
            for x, o, r in zip(res.candidates, res.candidate_outcomes, res.recheck_outcomes)]
    wrote(write_text(out / "candidates.csv", _csv(cand, CSV_COLUMNS + ("recheck_outcome",))))
    wrote(save_figure(plot_peak_growth(res.x0[:, 2], res.data["peak_u1"], res.data["peak_u2"], s["peak_growth"]),
                      out / "peak_growth.png", close=True))  # a subset of at most 20,000 points
    release(res.x0, res.data["peak_u1"], res.data["peak_u2"])
    from ._folder import write_report

    body = report_markdown(s, wall).split("\n", 1)[1]  # its title is the report's
    settings = [f"{args.n:,} scrambled-Sobol initial states, seed {args.seed}, eps = 0, the paper's law",
                "box: " + ", ".join(f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in s["box"].items()),
                *simulation_settings(s["simulation"])]
    wrote(write_report(out, args, title=f"Theorem 1 at scale: {s['n']:,} initial states", settings=settings,
                       results=body, definitions={**DEFINITIONS, **OUTCOME_DEFS, **METRICS}, units=UNITS, files=FILES))
    c = s["counts"]
    print(f"theorem: {s['n']:,} states, converged {c['converged']:,}, diverged {c['diverged']:,}, left_domain "
          f"{c['left_domain']:,}, undecided {c['undecided']:,}; counterexamples {s['counterexamples']}; "
          f"{wall:.1f} s", flush=True)
    return 0
