"""The API reference: one page per public module, rendered by mkdocstrings from the docstrings.

The public names are ``pvtol.__all__`` and the ``__all__`` of each public subpackage (a module
without ``__all__``: its names that do not start with an underscore). ``tests/test_docstrings.py``
checks that each of them has a numpydoc docstring (the Parameters, Returns and Raises sections that
mkdocstrings renders as tables).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).parent))
from public_api import PUBLIC_MODULES, public_names, top_level_home

import pvtol

nav = []
index = [
    "# API reference",
    "",
    "Every public name of pvtol, from its docstring. `import pvtol` gives the names below (each imported on "
    "first use); the subpackages and modules have a page each.",
    "",
    "| name | what it is | documented in |",
    "|---|---|---|",
]
for name in pvtol.__all__:
    if name == "__version__":
        index.append(f"| `pvtol.__version__` | the version, `{pvtol.__version__}` | |")
        continue
    home = top_level_home(name)
    obj = getattr(pvtol, name)
    doc = inspect.cleandoc(getattr(obj, "__doc__", None) or "") if callable(obj) else ""
    para = " ".join(doc.split("\n\n")[0].split())  # the docstring's first paragraph, on one line
    first = re.split(r"(?<=[.:;])\s", para, maxsplit=1)[0] if callable(obj) else "a constant"
    first = first.replace("|", "\\|")
    page = "index.md" if home == "pvtol._validate" else f"{home}.md"
    index.append(f"| [`pvtol.{name}`][{home}.{name}] | {first} | [`{home}`]({page}) |")
index += [
    "",
    "## `pvtol`: the names of the top level that no subpackage page shows",
    "",
    "::: pvtol._validate.PvtolInputError",
    "    options:",
    "      show_root_full_path: false",
    "",
]
with mkdocs_gen_files.open("reference/api/index.md", "w") as f:
    f.write("\n".join(index))
nav.append("* [pvtol](index.md)")

for module in PUBLIC_MODULES:
    mod = importlib.import_module(module)
    names = public_names(module)
    lines = [
        f"# `{module}`",
        "",
        f"::: {module}",
        "    options:",
        "      show_root_heading: false",
        "      show_root_toc_entry: false",
    ]
    # a name that is also a submodule (pvtol.model.linearize, the function, shadows pvtol.model.linearize,
    # the module): griffe finds the module, so the object is rendered at the path that defines it
    shadowed = (
        [
            n
            for n in names
            if importlib.util.find_spec(f"{module}.{n}") is not None and not inspect.ismodule(getattr(mod, n))
        ]
        if hasattr(mod, "__path__")
        else []
    )
    if names:
        lines += ["      members:"] + [f"        - {n}" for n in names if n not in shadowed]
    for n in shadowed:
        lines += ["", f"::: {getattr(mod, n).__module__}.{n}", "    options:", "      show_root_full_path: true"]
    with mkdocs_gen_files.open(f"reference/api/{module}.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    mkdocs_gen_files.set_edit_path(f"reference/api/{module}.md", mod.__file__)
    nav.append(f"* [{module}]({module}.md)")

with mkdocs_gen_files.open("reference/api/SUMMARY.md", "w") as f:
    f.write("\n".join(nav) + "\n")
