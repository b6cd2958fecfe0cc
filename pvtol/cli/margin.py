"""`pvtol margin`: the interval of plant ε over which hover stays locally exponentially stable."""

from __future__ import annotations

from ._common import controller_names, named, path, positive, prepare_folder, write_text, wrote

VALUE_OPTIONS = ("--controller", "--out", "--tol", "--eps-far")


def add_parser(sub) -> None:
    from ..analysis.margin import DEFAULT_EPS_FAR, DEFAULT_TOL

    p = sub.add_parser("margin", allow_abbrev=False, help="local robustness in eps: the Hurwitz interval of J(eps)",
                       description="Linearize the closed loop at hover, J(eps) = A(eps) + B(eps) K, for a controller "
                                   "designed on its nominal model and a plant with coupling eps; find the interval "
                                   "of eps containing 0 over which J is Hurwitz (bisection of the eigenvalues, "
                                   "checked by the Routh array of np.poly(J) and by the Hurwitz determinants as "
                                   "polynomials in eps, which decide an unbounded side). Writes margin.json, "
                                   "margin.npz, margin.png and report.md. A sub-second computation: no chunks.")
    p.add_argument("--controller", type=named("controller", controller_names), default="paper", metavar="NAME",
                   help=f"controller: {', '.join(controller_names())} (default: paper)")
    p.add_argument("--out", type=path, default="margin", metavar="DIR", help="results folder, created if missing "
                                                                  "(default: %(default)s)")
    p.add_argument("--tol", type=positive, default=DEFAULT_TOL, metavar="T",
                   help="bisection tolerance on each end (default: %(default)s)")
    p.add_argument("--eps-far", type=positive, default=DEFAULT_EPS_FAR, metavar="E",
                   help="how far out in |eps| the eigenvalue scan looks (default: %(default)s)")
    p.set_defaults(run=run, writes_folder=True)


def run(args) -> int:
    from .. import __version__
    from ..analysis.margin import stability_interval
    from ..analysis.runner import write_json, write_npz
    from ..viz import save_figure
    from ..viz.robustness import plot_margin

    out = prepare_folder("--out", args.out)
    res = stability_interval(args.controller, tol=args.tol, eps_far=args.eps_far)
    print(f"{args.controller}: J(eps) Hurwitz for eps in {res.interval_text()} "
          f"(eps_min = {res.eps_min}, eps_max = {res.eps_max}; Routh check "
          f"{'agrees' if res.routh_agrees else 'DISAGREES'})", flush=True)
    wrote(write_json(out / "margin.json", res.to_dict()))
    wrote(write_npz(out / "margin.npz", {"eps": res.grid, "eigenvalues": res.eigenvalues, "hurwitz": res.hurwitz,
                                         "routh_hurwitz": res.routh, "K": res.K, "char_poly_in_eps": res.char_poly}))
    wrote(save_figure(plot_margin(res), out / "margin.png", close=True))
    wrote(write_text(out / "report.md", f"# pvtol {__version__}: margin in eps, controller {args.controller}\n\n"
                                        f"{res.to_markdown()}\n\n![eigenvalues](margin.png)\n"))
    return 0
