"""Every public function and class (pvtol.__all__ and the public subpackages' __all__) has a docstring
that says what it takes (each named parameter), what it returns, and what it raises; the API
reference (docs/, mkdocstrings) is rendered from these docstrings."""

from __future__ import annotations

import enum
import importlib
import inspect
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))
from public_api import STRICT_MODULES, public_names  # noqa: E402


def _public_objects():
    seen = {}
    for module in STRICT_MODULES:
        mod = importlib.import_module(module)
        for name in public_names(module):
            obj = getattr(mod, name)
            if inspect.isclass(obj) or inspect.isfunction(obj) or hasattr(obj, "py_func"):
                seen.setdefault(id(obj), (f"{module}.{name}", obj))
    return sorted(seen.values(), key=lambda item: item[0])


def _source_file(obj) -> str:
    try:
        return Path(inspect.getsourcefile(getattr(obj, "py_func", obj))).resolve().relative_to(ROOT).as_posix()
    except (TypeError, ValueError):
        return ""


def _params(obj) -> list[str]:
    """The named parameters a user passes (the constructor's for a class)."""
    if inspect.isclass(obj) and issubclass(obj, enum.Enum):   # made from a value, not constructed
        return []
    target = getattr(obj, "py_func", obj)
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def _doc(obj) -> str:
    doc = obj.__doc__ or ""
    if inspect.isclass(obj) and "__init__" in vars(obj):
        doc += "\n" + (vars(obj)["__init__"].__doc__ or "")
    return doc


def problems(obj) -> list[str]:
    """What the docstring of obj does not say (empty: it says what it takes, returns and raises)."""
    doc = _doc(obj)
    auto = inspect.isclass(obj) and hasattr(obj, "__dataclass_fields__") and doc.startswith(f"{obj.__name__}(")
    if not doc.strip() or auto:   # a dataclass without one gets its signature as __doc__
        return ["no docstring"]
    out = [f"parameter {p!r} not described" for p in _params(obj) if not re.search(rf"\b{re.escape(p)}\b", doc)]
    is_class = inspect.isclass(obj)
    if is_class and issubclass(obj, BaseException):
        return out
    if not is_class:
        target = getattr(obj, "py_func", obj)
        returns_none = inspect.signature(target).return_annotation in (None, "None")
        if not returns_none and not re.search(r"\breturn|\byield|\bgives\b", doc, re.I):
            out.append("does not say what it returns")
    if _params(obj) and not re.search(r"\braise|PvtolInputError|never raises|does not raise", doc, re.I):
        out.append("does not say what it raises")
    return out


PUBLIC = _public_objects()


@pytest.mark.parametrize("qualname, obj", PUBLIC, ids=[q for q, _ in PUBLIC])
def test_public_name_says_what_it_takes_returns_and_raises(qualname, obj):
    assert problems(obj) == [], f"{qualname} ({_source_file(obj)}): " + "; ".join(problems(obj))


def test_the_check_fails_on_a_name_without_a_docstring_and_on_an_undescribed_parameter():
    def bare(a, b=1):
        return a

    def half(a, b=1):
        """Returns a; raises PvtolInputError if a is not finite."""
        return a

    assert problems(bare) == ["no docstring"]
    assert problems(half) == ["parameter 'b' not described"]
    assert len(PUBLIC) > 40  # the walk found the public API
