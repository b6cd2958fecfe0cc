"""What counts as pvtol's public API: one definition for the API reference and its tests.

The public names are ``pvtol.__all__`` and the ``__all__`` of each public subpackage and module
listed here; a module without ``__all__`` exports its names that do not start with an underscore
(functions and classes defined in it). ``pvtol.cli`` is documented by the CLI reference instead.
``tests/test_docstrings.py`` parses the docstring of each public function and class as numpydoc.
"""

from __future__ import annotations

import importlib
import inspect

#: the modules with a page in the API reference, in the order of the site's navigation
PUBLIC_MODULES = (
    "pvtol.model",
    "pvtol.controllers",
    "pvtol.simulation",
    "pvtol.integrators",
    "pvtol.viz",
    "pvtol.envs",
    "pvtol.interop.control",
    "pvtol.analysis.reproduce",
    "pvtol.analysis.closed_form",
    "pvtol.analysis.sampling",
    "pvtol.analysis.theorem",
    "pvtol.analysis.ltv",
    "pvtol.analysis.statistics",
    "pvtol.analysis.lyapunov",
    "pvtol.analysis.margin",
    "pvtol.analysis.sweep",
    "pvtol.analysis.edges",
    "pvtol.analysis.roa",
    "pvtol.analysis.compare",
    "pvtol.analysis.runner",
    "pvtol.analysis.store",
    "pvtol.analysis.schemas",
)


def public_names(module: str) -> list[str]:
    """The public names of a module: its ``__all__``, else its own non-underscore functions and classes."""
    mod = importlib.import_module(module)
    names = getattr(mod, "__all__", None)
    if names is not None:
        return list(names)
    return [
        n
        for n, o in vars(mod).items()
        if not n.startswith("_")
        and (inspect.isfunction(o) or inspect.isclass(o))
        and getattr(o, "__module__", None) == module
    ]


def top_level_home(name: str) -> str:
    """The module whose API page documents ``pvtol.<name>`` (``pvtol._validate`` for PvtolInputError)."""
    import pvtol

    obj = getattr(pvtol, name)
    for module in PUBLIC_MODULES:
        if name in public_names(module) and getattr(importlib.import_module(module), name) is obj:
            return module
    return "pvtol._validate"
