"""`pvtol compare`: every controller on one suite (the benchmark)."""

from __future__ import annotations

import csv
import io
import re

from ._common import (RUN_VALUE_OPTIONS, add_run_options, add_simulation_options, positive_int, run_options,
                      simulation_flags, simulation_options, write_text, wrote)

#: the option groups whose fields are flags of this command (the cases set the plant, sampling and limits)
GROUPS = ("integration",)
VALUE_OPTIONS = ("--controllers", "--cases", "--n-sample", "--roa-resolution", *simulation_flags(GROUPS),
                 *RUN_VALUE_OPTIONS)


FILES = {
    "summary.json": "controllers, cases, sample size, ROA resolution and one row per (controller, case) with every "
                    "column below; the run record",
    "report.md": "this report",
    "compare.csv": "the rows of summary.json as a table (one per (controller, case))",
    "compare.md": "one table per column, controllers x cases",
    "compare.png": "bars per column",
    "example.png": "the paper's example (eps = 0, 20 s) for every controller",
}
#: the columns of compare.csv and the rows of summary.json
COLUMNS = {
    "controller, case": "the pair of the row; the case changes one thing from the nominal (eps = 0, continuous "
                        "feedback, no limits, no noise): eps=E the plant's eps (every law told it; paper ignores it), "
                        "hold=H sample-and-hold, thrust[0,4] u1 in [0, 4], noise sigma 0.01 on every state with hold "
                        "10 ms",
    "converged_fraction": "the share of the Sobol sample that converged",
    "settling_median, settling_p95": "median / 95th percentile settling time of the converged sample states",
    "peak_u1": "the largest peak |u1| over the sample", "min_u1": "the lowest u1 over the sample",
    "peak_u2": "the largest peak |u2| over the sample", "effort_median": "the median control effort over the sample",
    "example_outcome, example_settling": "the paper's example (2, 4, pi/3, 3, 1, 1): outcome and settling time",
    "roa_converged_fraction": "the share of the theta x theta_dot slice (-pi/2, pi/2) x [-5, 5] that converged",
}


def _names(text: str) -> tuple[str, ...]:
    """Comma-separated names; a comma inside brackets belongs to the name (the case thrust[0,4])."""
    return tuple(p.strip() for p in re.split(r",(?![^\[]*\])", text) if p.strip())


def add_parser(sub) -> None:
    from ..analysis.compare import CASES

    p = sub.add_parser("compare", allow_abbrev=False, help="benchmark the controllers side by side",
                       description="Run every controller on one suite: the paper's initial state, a Sobol sample "
                                   "of initial states and a theta x theta_dot ROA slice, for the cases "
                                   f"{', '.join(CASES)}. Writes compare.csv (one row per controller and case), "
                                   "compare.md, summary.json, compare.png (bars per metric) and example.png (the "
                                   "paper's example for every controller).")
    p.add_argument("--controllers", type=_names, metavar="A,B,...", help="controllers (default: all)")
    p.add_argument("--cases", type=_names, metavar="A,B,...", help=f"cases (default: all of {', '.join(CASES)})")
    p.add_argument("--n-sample", type=positive_int, default=64, metavar="N",
                   help="sampled initial states, rounded up to a power of two (default: %(default)s)")
    p.add_argument("--roa-resolution", type=positive_int, default=16, metavar="R",
                   help="cells per side of the ROA slice (default: %(default)s)")
    add_simulation_options(p, GROUPS)  # every field of the groups (pvtol.simulation.options)
    add_run_options(p, "compare", 1, chunk_help="pairs per saved chunk: a chunk is one (controller, case) pair, one "
                                               "controller run on one case's whole suite (the example, the sample "
                                               "and the ROA slice); only 1 is supported (default: %(default)s)")
    p.set_defaults(run=run)


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def run(args) -> int:
    import numpy as np

    import pvtol
    from ..analysis.compare import METRICS, compare
    from ..viz import plot_states_and_inputs, save_figure
    from ..viz._labels import equals
    from ..viz.compare import plot_comparison

    if args.chunk_size != 1:
        from .. import PvtolInputError

        raise PvtolInputError(f"--chunk-size: compare saves one (controller, case) pair per chunk; give 1 (the "
                              f"default), not {args.chunk_size}")
    opts = run_options(args)
    out = opts["folder"]
    comp = compare(args.controllers, cases=args.cases, n_sample=args.n_sample, roa_resolution=args.roa_resolution,
                   **simulation_options(args, GROUPS), **opts)
    tables = "\n\n".join(f"### {m}\n\n{comp.to_markdown(m)}" for m in METRICS)
    print(comp.to_markdown("converged_fraction"), flush=True)
    wrote(write_text(out / "compare.csv", _csv(comp.rows())))
    wrote(write_text(out / "compare.md", f"# pvtol compare\n\n{tables}\n"))
    from ..analysis import compare as C
    from ._folder import METRICS as M, OUTCOMES, UNITS, write_report, write_summary

    wrote(write_summary(out, args, {"controllers": comp.controllers, "cases": comp.cases, "n_sample": comp.n_sample,
                                    "roa_resolution": comp.roa_resolution,
                                    "settings": {"t_final": C.T_FINAL, "converge_tol": C.CONVERGE_TOL,
                                                 "noise_converge_tol": C.NOISE_CONVERGE_TOL,
                                                 "noise_sigma": C.NOISE_SIGMA, "method": "dop853",
                                                 "cases": C.CASES,
                                                 "box": {"low": C.BOX_LO.tolist(), "high": C.BOX_HI.tolist()}},
                                    "rows": comp.rows()}, units=UNITS, files=FILES))
    settings = [f"controllers: {', '.join(comp.controllers)}", f"cases: {', '.join(comp.cases)}",
                f"horizon t_final = {C.T_FINAL:g}; early stop at ||state|| < {C.CONVERGE_TOL:g} (under noise "
                f"< {C.NOISE_CONVERGE_TOL:g}); the simulator's defaults otherwise (dop853, rtol 1e-8, atol 1e-10, "
                "settle_tol 1e-2, diverge_bound 1e6)",
                f"sample: {comp.n_sample} scrambled-Sobol states (seed 0) in x, y in [-5, 5], theta in [-pi/3, pi/3], "
                "x_dot, y_dot in [-3, 3], theta_dot in [-1, 1]",
                f"ROA slice: {comp.roa_resolution} x {comp.roa_resolution} cell centres of theta x theta_dot over "
                "(-pi/2, pi/2) x [-5, 5], the other states at the paper's x0"]
    wrote(write_report(out, args, title="Every controller on one suite", settings=settings,
                       results=f"{tables}\n\n![comparison](compare.png)\n\n![example](example.png)",
                       definitions={**COLUMNS, **OUTCOMES, **M}, units=UNITS, files=FILES))
    wrote(save_figure(plot_comparison(comp), out / "compare.png", close=True))
    example = {name: pvtol.simulate(pvtol.PAPER_X0, 20.0, controller=name, t_eval=np.linspace(0, 20, 401))
               for name in comp.controllers}
    title = f"The paper's example, every controller ({equals('eps', 0)})"
    wrote(save_figure(plot_states_and_inputs(example, title=title), out / "example.png", close=True))
    return 0
