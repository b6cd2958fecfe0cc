"""`pvtol reproduce`: the paper's section 5 (Figs. 2 and 3, trajectories, summary table)."""

from __future__ import annotations

from .. import __version__
from ._common import (
    add_overwrite,
    add_simulation_options,
    path,
    positive,
    prepare_folder,
    simulation_flags,
    simulation_options,
    write_text,
    wrote,
)

#: the option groups whose fields are flags of this command (the runs set eps and the output times)
GROUPS = ("integration",)
VALUE_OPTIONS = ("--out", "--t-final", "--dt-out", *simulation_flags(GROUPS))

#: the files of the folder (names or patterns): what report.md lists, what --overwrite removes
FILES = {
    "summary.json": "the table and the setup (x0, eps, horizon, method, tolerances), with the run record",
    "report.md": "this report",
    "summary.md": "the table alone, as printed",
    "trajectory_eps*.csv": "each trajectory: t, x, y, theta, x_dot, y_dot, theta_dot, u1, u2 on the output grid",
    "fig2_states_eps*.png": "Fig. 2: the states, for the largest eps and eps = 0",
    "fig3_states_inputs_eps*.png": "Fig. 3: states and inputs, for the largest eps and eps = 0",
    "fig3_states_inputs_all_eps.png": "Fig. 3 for every eps, overlaid",
}


def add_parser(sub) -> None:
    rep = sub.add_parser(
        "reproduce",
        allow_abbrev=False,
        help="reproduce the paper's section 5 (Figs. 2, 3)",
        description="Run the paper's section-5 example (x0 = (2, 4, pi/3, 3, 1, 1)) for "
        "eps = 0, 0.1, 0.2, 0.3; write Figs. 2 and 3 for eps = 0.3 and 0 (PNG), "
        "each trajectory (CSV), and the summary table (summary.md, summary.json).",
    )
    rep.add_argument(
        "--out",
        type=path,
        default="reproduce",
        metavar="DIR",
        help="output folder, created if missing (default: %(default)s)",
    )
    rep.add_argument(
        "--t-final",
        type=positive,
        default=20.0,
        metavar="T",
        help="horizon in seconds (default: %(default)s, the span of the paper's figures)",
    )
    rep.add_argument(
        "--dt-out", type=positive, default=0.01, metavar="DT", help="spacing of the output grid (default: %(default)s)"
    )
    add_simulation_options(rep, GROUPS)  # every field of the groups (pvtol.simulation.options)
    add_overwrite(rep)
    rep.set_defaults(run=run, writes_folder=True)


def run(args) -> int:
    from ..analysis.reproduce import reproduce
    from ..viz import plot_states, plot_states_and_inputs, save_figure

    out = prepare_folder("--out", args.out)
    rep = reproduce(t_final=args.t_final, dt_out=args.dt_out, **simulation_options(args, GROUPS))
    print(rep.summary_text(), flush=True)
    # each file as soon as it is ready: the cheap ones first, so a failure later loses nothing
    for e, res in rep.results.items():
        wrote(res.to_csv(out / f"trajectory_eps{e:g}.csv"))
    wrote(write_text(out / "summary.md", f"# pvtol {__version__}: the paper's section 5\n\n{rep.to_markdown()}\n"))
    from ._folder import UNITS, write_report, write_summary

    wrote(write_summary(out, args, rep.to_dict(), units=UNITS, files=FILES))
    wrote(write_report(out, args, rep.report(), files=FILES))
    for e in (max(rep.eps), 0.0):
        res = rep.result(e)
        wrote(save_figure(plot_states(res), out / f"fig2_states_eps{e:g}.png", close=True))
        wrote(save_figure(plot_states_and_inputs(res), out / f"fig3_states_inputs_eps{e:g}.png", close=True))
    wrote(save_figure(plot_states_and_inputs(rep.batch), out / "fig3_states_inputs_all_eps.png", close=True))
    return 0
