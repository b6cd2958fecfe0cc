"""`pvtol lyapunov`: the Lyapunov argument of the paper's section 4, along sampled trajectories."""

from __future__ import annotations

import math

from ._common import (RUN_VALUE_OPTIONS, add_run_options, add_simulation_options, positive, positive_int,
                      run_options, seed, simulation_flags, simulation_options, wrote)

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
DEFINITIONS = {
    "z, r2, r3": "the section-4 coordinates of the paper's law; r2 = -a_y y_dot - b_y y",
    "P": "the solution of A'P + PA = -2I",
    "V": "z'Pz + 2 int_t^inf r3^2 dt (the tail beyond the horizon from the closed form)",
    "V-dot": "2 z'P z-dot - 2 r3^2",
    "T": "the time after which |r2| < 1/10 for good (undetermined: not by the horizon)",
    "violation": "V-dot > 0 at some t >= T on the output grid",
    "guaranteed_r2_bound": "the sharp |r2| below which V-dot < 0 for every r3 (the paper needs 1/10)",
}


def add_parser(sub) -> None:
    from ..analysis.lyapunov import DEFAULTS

    p = sub.add_parser(
        "lyapunov", allow_abbrev=False, help="check V-dot <= 0 after |r2| < 1/10 (section 4) on sampled trajectories",
        description="Evaluate V = z'Pz + 2 int_t^inf r3^2 (A'P + PA = -2I) and V-dot = 2 z'P z-dot - 2 r3^2 along "
                    "eps = 0 trajectories from N scrambled-Sobol states (the theorem box by default); find T after "
                    "which |r2| < 1/10 for good and report max V-dot over t >= T and every violation; plot V, V-dot "
                    "for the paper's example.")
    p.add_argument("--n", type=positive_int, default=DEFAULTS["n"], metavar="N",
                   help="number of initial states (default: %(default)s)")
    p.add_argument("--box", metavar="NAME=LO:HI,...", help="change ranges of the box (as in pvtol theorem)")
    p.add_argument("--seed", type=seed, default=DEFAULTS["seed"], metavar="S", help="Sobol seed (default: %(default)s)")
    p.add_argument("--t-final", type=positive, default=DEFAULTS["t_final"], metavar="T",
                   help="horizon in s (default: %(default)s)")
    p.add_argument("--dt-out", type=positive, default=DEFAULTS["dt_out"], metavar="DT",
                   help="output grid on which V-dot is checked (default: %(default)s)")
    # the simulation's flags: every field of these groups (pvtol.simulation.options), the check's defaults
    add_simulation_options(p, GROUPS, defaults=DEFAULTS)
    add_run_options(p, "lyapunov", DEFAULTS["chunk_size"])
    p.set_defaults(run=run)


def _g(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def report_markdown(s: dict, wall: float) -> str:
    T = s["T"]
    va = s["vdot_max_after_T"]
    ex = s["example"]
    P = s["P"]
    lines = [f"# Section 4 numerically: {s['n']:,} trajectories, eps = 0", "",
             f"P from A'P + PA = -2I: [[{P[0][0]:.6g}, {P[0][1]:.6g}], [{P[1][0]:.6g}, {P[1][1]:.6g}]]. "
             f"Sharp bound: V-dot < 0 for every r3 whenever |r2| < {s['guaranteed_r2_bound']:.6g} "
             f"(the paper needs 1/10).", "",
             f"T (|r2| < 1/10 after): p50 {_g(T['p50'])}, p90 {_g(T['p90'])}, p99 {_g(T['p99'])}, "
             f"p99.9 {_g(T['p99.9'])}, max {_g(T['max'])}, min {_g(T['min'])}; undetermined {T['undetermined']}.", "",
             f"max over t >= T of V-dot: largest over all trajectories {_g(va['max'])}; of V-dot / (|z|^2 + r3^2): "
             f"{_g(va['max_relative'])}. **Violations (V-dot > 0 at some t >= T): {s['violations']}.**", "",
             f"Before T, V-dot > 0 somewhere on {s['positive_vdot_before_T']['trajectories']:,} trajectories "
             f"(max {_g(s['positive_vdot_before_T']['max'])}): V is not decreasing before T on those, so the paper's "
             f"waiting time T is not vacuous.", "",
             f"Paper's example: T = {ex['T']:.4f}, V(0) = {ex['V0']:.6g}, max V-dot after T {_g(ex['vdot_max_after'])}, "
             f"max V-dot before T {_g(ex['vdot_max_before'])}; V-dot formula vs gradient of V: relative "
             f"{_g(ex['vdot_formula_vs_gradient_of_V_rel'])}.", "",
             f"Tail of the integral beyond the horizon (closed form): at most {_g(s['tail']['beyond_horizon_max'])}. "
             f"{s['grid_note']}."]
    for v in s["violation_list"][:20]:
        lines.append(f"- violation: x0 = {v['state']}, t = {v['t']:.4g}, V-dot = {v['vdot']:.4g}, T = {v['T']:.4g}")
    return "\n".join(lines) + "\n"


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
    res = run_lyapunov(args.n, box=box, seed=args.seed, t_final=args.t_final, dt_out=args.dt_out,
                       chunk_size=args.chunk_size, **simulation_options(args, GROUPS), **opts)
    wall = time.perf_counter() - t0
    s = res["summary"]
    s["wall_time_s"] = wall
    ex = res["example"]
    from ._folder import STATUSES, UNITS, simulation_settings, write_report, write_summary

    wrote(write_summary(out, args, s, units=UNITS, files=FILES))
    wrote(write_npz(out / "lyapunov.npz", {"x0": res["x0"], **res["data"], "example_t": ex["t"],
                                          "example_V": ex["V"][0], "example_vdot": ex["vdot"][0],
                                          "example_r2": ex["r2"][0]}))
    wrote(save_figure(plot_lyapunov(ex["t"], ex["V"][0], ex["vdot"][0], float(ex["T"][0])),
                      out / "lyapunov_example.png", close=True))
    settings = [f"{s['n']:,} scrambled-Sobol initial states, seed {args.seed}, eps = 0, the paper's law",
                "box: " + ", ".join(f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in s["box"].items()),
                *simulation_settings(s["simulation"])]
    wrote(write_report(out, args, title=f"Section 4 numerically: {s['n']:,} trajectories, eps = 0",
                       settings=settings, results=report_markdown(s, wall).split("\n", 1)[1],
                       definitions={**DEFINITIONS, **{f"status {k}": v for k, v in STATUSES.items()}}, units=UNITS,
                       files=FILES))
    T = s["T"]
    print(f"lyapunov: {s['n']:,} trajectories; T median {T['p50']:.3g}, max {T['max']:.3g}; violations of "
          f"V-dot <= 0 after T: {s['violations']}; {wall:.1f} s", flush=True)
    return 0
