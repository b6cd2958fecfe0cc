"""Every public function and class (``pvtol.__all__`` and the public modules' ``__all__``), and every
public method with parameters of those classes, has a numpydoc docstring, parsed here by griffe's numpy
parser, the parser the API reference (mkdocstrings, ``docstring_style: numpy``) renders its parameter
tables with: a summary line, a ``Parameters`` section that names exactly the parameters of the
signature (a class: its constructor's), in order, a ``Returns`` (or ``Yields``) section where the
function returns something, and no Sphinx role (":meth:`x`" renders literally)."""

from __future__ import annotations

import ast
import enum
import importlib
import inspect
import logging
import re
import sys
import textwrap
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))
from public_api import PUBLIC_MODULES, public_names  # noqa: E402

SPHINX_ROLE = re.compile(r":(?:[a-z]+:)?[a-z]+:`")


def _home(obj) -> str:
    return getattr(getattr(obj, "py_func", obj), "__module__", "") or ""


def _public_objects():
    seen = {}
    for module in ("pvtol", *PUBLIC_MODULES):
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


def _signature_params(obj) -> list[str]:
    """The parameters a user passes, as numpydoc names them (``*args``, ``**options``); a class: its
    constructor's."""
    if inspect.isclass(obj) and issubclass(obj, enum.Enum):  # made from a value, not constructed
        return []
    target = getattr(obj, "py_func", obj)
    if "__signature__" in vars(target):  # griffe (the API reference) reads the signature written in the source
        target = target.__init__ if inspect.isclass(target) else type(target)(target.__code__, target.__globals__)
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    star = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return [star.get(p.kind, "") + p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _doc(obj) -> str:
    """The docstring the API reference shows: a class's with its ``__init__``'s (merge_init_into_class)."""
    doc = inspect.cleandoc(obj.__doc__ or "")
    if inspect.isclass(obj) and "__init__" in vars(obj) and vars(obj)["__init__"].__doc__:
        doc += "\n\n" + inspect.cleandoc(vars(obj)["__init__"].__doc__)
    return doc


def _returns_something(func) -> bool:
    """Whether the function's own body returns a value or yields (nested functions not counted)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return inspect.signature(func).return_annotation not in (None, "None", inspect.Signature.empty)
    node = tree.body[0]

    def walk(n):
        for child in ast.iter_child_nodes(n):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue
            if isinstance(child, (ast.Yield, ast.YieldFrom)):
                return True
            if (
                isinstance(child, ast.Return)
                and child.value is not None
                and not (isinstance(child.value, ast.Constant) and child.value.value is None)
            ):
                return True
            if walk(child):
                return True
        return False

    return walk(node)


class _Warnings(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def parse(doc: str):
    """The numpy-style sections of a docstring and griffe's warnings about its form (the ones the strict
    docs build would stop on; a parameter without a type is fine: the signature's annotation, or none)."""
    handler = _Warnings()
    logger = logging.getLogger("griffe")
    logger.addHandler(handler)
    try:
        sections = griffe.Docstring(doc).parse("numpy")
    finally:
        logger.removeHandler(handler)
    return sections, [m for m in handler.messages if "No type" not in m]


def problems(obj) -> list[str]:
    """What is wrong with obj's docstring as numpydoc (empty: nothing)."""
    doc = _doc(obj)
    auto = inspect.isclass(obj) and hasattr(obj, "__dataclass_fields__") and doc.startswith(f"{obj.__name__}(")
    if not doc.strip() or auto:  # a dataclass without one gets its signature as __doc__
        return ["no docstring"]
    out = [f"Sphinx role {m.group(0)!r} (use plain backticks)" for m in SPHINX_ROLE.finditer(doc)]
    sections, warnings = parse(doc)
    out += [f"numpydoc: {w.split(': ', 1)[-1]}" for w in warnings]
    kinds = [s.kind.value for s in sections]
    if not kinds or kinds[0] != "text" or doc.split("\n", 1)[0].strip() in ("Parameters", "Returns"):
        out.append("no summary line")
    documented = [p.name for s in sections if s.kind.value == "parameters" for p in s.value]
    wanted = _signature_params(obj)
    if inspect.isclass(obj) and issubclass(obj, BaseException):  # made by the package, not by a user
        wanted = documented
    if documented != wanted:
        missing = [p for p in wanted if p not in documented]
        extra = [p for p in documented if p not in wanted]
        what = []
        if missing:
            what.append("not in Parameters: " + ", ".join(missing))
        if extra:
            what.append("in Parameters but not in the signature: " + ", ".join(extra))
        out.append("; ".join(what) or f"Parameters in the order {documented}, the signature's is {wanted}")
    if (
        not inspect.isclass(obj)
        and _returns_something(getattr(obj, "py_func", obj))
        and not {"returns", "yields"} & set(kinds)
    ):
        out.append("returns a value but has no Returns section")
    return out


PUBLIC = _public_objects()


def _public_methods():
    """The methods with parameters that the checked classes define (``__call__`` included; properties,
    compiled laws held as static methods and inherited methods are not theirs to document)."""
    out = {}
    for qualname, cls in PUBLIC:
        if not inspect.isclass(cls) or issubclass(cls, (enum.Enum, BaseException)):
            continue
        for name, member in vars(cls).items():
            func = getattr(member, "__func__", member)  # a classmethod's or staticmethod's function
            if (name.startswith("_") and name != "__call__") or not inspect.isfunction(func):
                continue
            if _signature_params(func):
                out.setdefault(id(func), (f"{qualname}.{name}", func))
    return sorted(out.values(), key=lambda item: item[0])


METHODS = _public_methods()


@pytest.mark.parametrize("qualname, obj", PUBLIC, ids=[q for q, _ in PUBLIC])
def test_public_name_has_a_numpydoc_docstring(qualname, obj):
    assert problems(obj) == [], f"{qualname} ({_source_file(obj)}): " + "; ".join(problems(obj))


@pytest.mark.parametrize("qualname, method", METHODS, ids=[q for q, _ in METHODS])
def test_public_method_has_a_numpydoc_docstring(qualname, method):
    assert problems(method) == [], f"{qualname} ({_source_file(method)}): " + "; ".join(problems(method))


def _checked_modules():
    """The public modules (and their submodules) whose docstrings are checked."""
    import pvtol

    names = {m.__name__ for q, o in PUBLIC if (m := sys.modules.get(_home(o)))} | {"pvtol"}
    names |= set(PUBLIC_MODULES)
    return sorted(
        n
        for n in names
        if n.startswith("pvtol") and n in sys.modules and getattr(sys.modules[n], "__file__", None) and pvtol
    )


@pytest.mark.parametrize("module", _checked_modules())
def test_no_sphinx_role_in_a_module_its_classes_and_their_methods(module):
    """The module docstring, and every docstring of its classes and their methods, properties included."""
    mod = sys.modules[module]
    docs = {module: mod.__doc__ or ""}
    for name, obj in vars(mod).items():
        if inspect.isclass(obj) and obj.__module__ == module:
            docs[f"{module}.{name}"] = obj.__doc__ or ""
            for attr, member in vars(obj).items():
                target = member.fget if isinstance(member, property) else getattr(member, "__func__", member)
                docs[f"{module}.{name}.{attr}"] = (
                    getattr(target, "__doc__", None) or "" if callable(target) or isinstance(member, property) else ""
                )
        elif (inspect.isfunction(obj) or hasattr(obj, "py_func")) and _home(obj) == module:
            docs[f"{module}.{name}"] = getattr(obj, "__doc__", None) or ""
    found = {k: SPHINX_ROLE.findall(v) for k, v in docs.items() if SPHINX_ROLE.search(v)}
    assert found == {}


def test_the_check_finds_each_kind_of_fault():
    def bare(a, b=1):
        return a

    def prose(a, b=1):
        """Returns a; raises PvtolInputError if a is not finite; b is ignored."""
        return a

    def good(a, b=1, **options):
        """Half of a.

        Parameters
        ----------
        a : float
            The number.
        b : int
            Ignored.
        **options
            Ignored too.

        Returns
        -------
        float
            a / 2.
        """
        return a / 2

    def half(a, b=1):
        """Half of a, see :func:`good`.

        Parameters
        ----------
        a : float
            The number.
        c : int
            Not a parameter.
        """
        return a / 2

    def swapped(a, b=1):
        """Nothing.

        Parameters
        ----------
        b : int
            Ignored.
        a : float
            Ignored.
        """

    assert problems(bare) == ["no docstring"]
    assert "not in Parameters: a, b" in problems(prose) and "returns a value but has no Returns section" in problems(
        prose
    )
    assert problems(good) == []
    assert problems(half) == [
        "Sphinx role ':func:`' (use plain backticks)",
        "not in Parameters: b; in Parameters but not in the signature: c",
        "returns a value but has no Returns section",
    ]
    assert problems(swapped) == ["Parameters in the order ['b', 'a'], the signature's is ['a', 'b']"]
    assert len(PUBLIC) > 40 and len(METHODS) > 20  # the walk found the public API
