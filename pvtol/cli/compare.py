"""`pvtol compare`: every controller on one suite (the benchmark)."""

from __future__ import annotations

import csv
import io
import re

from ._common import (
    RUN_VALUE_OPTIONS,
    add_run_options,
    add_simulation_options,
    positive_int,
    run_options,
    simulation_flags,
    simulation_options,
    write_text,
    wrote,
)

#: the option groups whose fields are flags of this command (the cases set the plant, sampling and limits)
GROUPS = ("integration",)
VALUE_OPTIONS = (
    "--controllers",
    "--cases",
    "--n-sample",
    "--roa-resolution",
    *simulation_flags(GROUPS),
    *RUN_VALUE_OPTIONS,
)


FILES = {
    "summary.json": "controllers, cases, sample size, ROA resolution and one row per (controller, case) with every "
    "column below; the run record",
    "report.md": "this report",
    "compare.csv": "the rows of summary.json as a table (one per (controller, case))",
    "compare.md": "one table per column, controllers x cases",
    "compare.png": "bars per column",
    "example.png": "the paper's example (eps = 0, 20 s) for every controller",
}


def _names(text: str) -> tuple[str, ...]:
    """Comma-separated names; a comma inside brackets belongs to the name (the case thrust[0,4])."""
    return tuple(p.strip() for p in re.split(r",(?![^\[]*\])", text) if p.strip())


def add_parser(sub) -> None:
    from ..analysis.compare import CASES

    p = sub.add_parser(
        "compare",
        allow_abbrev=False,
        help="benchmark the controllers side by side",
        description="Run every controller on one suite: the paper's initial state, a Sobol sample "
        "of initial states and a theta x theta_dot ROA slice, for the cases "
        f"{', '.join(CASES)}. Writes compare.csv (one row per controller and case), "
        "compare.md, summary.json, compare.png (bars per metric) and example.png (the "
        "paper's example for every controller).",
    )
    p.add_argument("--controllers", type=_names, metavar="A,B,...", help="controllers (default: all)")
    p.add_argument("--cases", type=_names, metavar="A,B,...", help=f"cases (default: all of {', '.join(CASES)})")
    p.add_argument(
        "--n-sample",
        type=positive_int,
        default=64,
        metavar="N",
        help="sampled initial states, rounded up to a power of two (default: %(default)s)",
    )
    p.add_argument(
        "--roa-resolution",
        type=positive_int,
        default=16,
        metavar="R",
        help="cells per side of the ROA slice (default: %(default)s)",
    )
    add_simulation_options(p, GROUPS)  # every field of the groups (pvtol.simulation.options)
    add_run_options(
        p,
        "compare",
        1,
        chunk_help="pairs per saved chunk: a chunk is one (controller, case) pair, one "
        "controller run on one case's whole suite (the example, the sample "
        "and the ROA slice); only 1 is supported (default: %(default)s)",
    )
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

    from ..analysis.compare import compare
    from ..viz import plot_states_and_inputs, save_figure
    from ..viz._labels import equals
    from ..viz.compare import plot_comparison

    if args.chunk_size != 1:
        from .. import PvtolInputError

        raise PvtolInputError(
            f"--chunk-size: compare saves one (controller, case) pair per chunk; give 1 (the "
            f"default), not {args.chunk_size}"
        )
    opts = run_options(args)
    out = opts["folder"]
    comp = compare(
        args.controllers,
        cases=args.cases,
        n_sample=args.n_sample,
        roa_resolution=args.roa_resolution,
        **simulation_options(args, GROUPS),
        **opts,
    )
    print(comp.summary_text(), flush=True)
    wrote(write_text(out / "compare.csv", _csv(comp.rows())))
    wrote(write_text(out / "compare.md", f"# pvtol compare\n\n{comp.tables_markdown()}\n"))
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(out, args, comp.to_dict(), units=UNITS, files=FILES))
    wrote(write_report(out, args, comp.report(), files=FILES))
    wrote(save_figure(plot_comparison(comp), out / "compare.png", close=True))
    example = {
        name: pvtol.simulate(pvtol.PAPER_X0, 20.0, controller=name, t_eval=np.linspace(0, 20, 401))
        for name in comp.controllers
    }
    title = f"The paper's example, every controller ({equals('eps', 0)})"
    wrote(save_figure(plot_states_and_inputs(example, title=title), out / "example.png", close=True))
    return 0
