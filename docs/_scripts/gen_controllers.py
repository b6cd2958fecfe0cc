"""One page per controller, generated from the controllers themselves (run by mkdocs-gen-files).

Everything on a controller page comes from the code at build time: the name and class from
``pvtol.controllers.REGISTRY``, the equations and the citation from the module's docstring, the
constructor's defaults from the class, the linear margin in the plant's ε from
``pvtol.analysis.margin.stability_interval`` (the analysis behind ``pvtol margin``), and a small
``pvtol.analysis.compare.compare`` run (sizes in ``_common.COMPARE_SIZE``). So a page cannot
disagree with the code it documents: change the code and the next build changes the page.
"""

from __future__ import annotations

import inspect
import math
import re
import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).parent))
from _common import COMPARE_SIZE, fence

import pvtol
from pvtol.analysis import compare as C
from pvtol.analysis import margin


def reconstruction(doc: str) -> str | None:
    """The module docstring's paragraph that says what is a reconstruction, or None."""
    for para in re.split(r"\n\s*\n", doc):
        if re.search(r"reconstruction", para, re.I):
            return " ".join(line.strip() for line in para.splitlines())
    return None


def interval(m) -> str:
    lo = "−∞" if m.eps_min is None or not math.isfinite(m.eps_min) else f"{m.eps_min:.4g}"
    hi = "+∞" if m.eps_max is None or not math.isfinite(m.eps_max) else f"{m.eps_max:.4g}"
    return f"ε ∈ ({lo}, {hi})"


def extended_interval(ctrl, h: float = 1e-5):
    """The Hurwitz interval in the plant's ε of a dynamic controller's closed loop (plant + its states)."""
    import numpy as np

    from pvtol.model import accelerations

    p = ctrl.params_array()
    n = 6 + ctrl.n_states
    hover = np.concatenate([ctrl.reference_state, ctrl.initial_states(ctrl.reference_state[None, :])[0]])

    def rhs(y, eps):
        u, ds = np.zeros(2), np.zeros(n)
        status = ctrl.law.py_func(0.0, y, p, u, ds)
        assert status == 0, "the law is defined near hover"
        a = accelerations.py_func(y[2], u[0], u[1], eps, ctrl.model.gravity)
        return np.array([*y[3:6], *a, *ds[6:]])

    def jacobian(eps):
        return np.column_stack([(rhs(hover + h * e, eps) - rhs(hover - h * e, eps)) / (2 * h) for e in np.eye(n)])

    J0 = jacobian(0.0)
    return margin.affine_interval(J0, jacobian(1.0) - J0, what=f"the {ctrl.name} closed loop")


names = pvtol.controllers.available()
comparison = C.compare(names, progress=False, **COMPARE_SIZE)
cols = {
    "converged_fraction": "converged (sample)",
    "roa_converged_fraction": "ROA slice",
    "settling_median": "median settling",
    "peak_u1": "worst peak \\|u1\\|",
    "min_u1": "lowest u1",
    "peak_u2": "worst peak \\|u2\\|",
    "effort_median": "median effort",
    "example_outcome": "paper's example",
}
rows = {(r["controller"], r["case"]): r for r in comparison.rows()}

nav = ["* [The controllers, side by side](index.md)"]
for name in names:
    cls = pvtol.controllers.REGISTRY[name]
    module = sys.modules[cls.__module__]
    ctrl = pvtol.controllers.make(name)
    try:
        margin_text = (
            f"Designed on ε = 0 (its default nominal model), hover is locally exponentially stable for the "
            f"plant's **{interval(margin.stability_interval(name))}** (`pvtol margin --controller {name}`; "
            f"bisection to {margin.DEFAULT_TOL:g})."
        )
    except pvtol.PvtolInputError as exc:  # dynamic controllers: the same engine on the extended closed loop
        m = extended_interval(ctrl)
        margin_text = (
            f"`pvtol margin --controller {name}` takes static state feedback only ({exc}). "
            f"This build linearizes the extended closed loop instead (the plant and the controller's "
            f"{ctrl.n_states} own states, by central differences of the law's and the field's own "
            f"source at hover) and hands J(ε) = J0 + ε J1 to the engine of `pvtol margin`, "
            f"`pvtol.analysis.margin.affine_interval`: hover is locally exponentially stable for the "
            f"plant's **{interval(m)}** (designed on ε = 0; bisection to {margin.DEFAULT_TOL:g})."
        )
    recon = reconstruction(module.__doc__ or "")
    page = [
        f"# `{name}`: {cls.__name__}",
        "",
        f"`pvtol.controllers.make({name!r})`, `pvtol simulate --controller {name}`; "
        f"class [`pvtol.controllers.{cls.__name__}`][pvtol.controllers.{cls.__name__}], "
        f"{ctrl.n_states} state(s) of its own. This page is generated at each build from the module's "
        "docstring and from runs of the code.",
        "",
    ]
    page += [
        '!!! note "What is a reconstruction"' if recon else '!!! note "Reconstruction"',
        "",
        "    " + (recon or "None: this module implements the published law as stated in its source."),
        "",
    ]
    page += ["## Linear margin in the plant's ε", "", margin_text, ""]
    page += [
        "## In `compare`, at build size",
        "",
        f"A small run of the suite of `pvtol compare` ({COMPARE_SIZE['n_sample']} Sobol initial states, a "
        f"{COMPARE_SIZE['roa_resolution']} × {COMPARE_SIZE['roa_resolution']} ROA slice, "
        f"{C.T_FINAL:g} time units), computed by this build; the full run (64 states, 16 × 16) is on "
        "[the controllers, side by side](index.md), with its command.",
        "",
        "| case | " + " | ".join(cols.values()) + " |",
        "|---|" + "--:|" * len(cols),
    ]
    for case in COMPARE_SIZE["cases"]:
        r = rows[(name, case)]
        cells = [
            v if isinstance(v, str) else ("—" if not math.isfinite(v) else f"{v:.3g}") for v in (r[k] for k in cols)
        ]
        page.append(f"| {case} | " + " | ".join(cells) + " |")
    page += ["", "## Defaults", "", fence(repr(ctrl), "text"), ""]
    page += [
        "## Equations and citation (the module's docstring)",
        "",
        fence(inspect.cleandoc(module.__doc__ or ""), "text"),
        "",
    ]
    page += ["## The class", "", fence(inspect.cleandoc(cls.__doc__ or ""), "text"), ""]
    with mkdocs_gen_files.open(f"controllers/{name}.md", "w") as f:
        f.write("\n".join(page))
    mkdocs_gen_files.set_edit_path(f"controllers/{name}.md", Path(module.__file__).relative_to(Path.cwd()).as_posix())
    nav.append(f"* [{name}]({name}.md)")

with mkdocs_gen_files.open("controllers/SUMMARY.md", "w") as f:
    f.write("\n".join(nav) + "\n")
