"""Controllers: one interface (`Controller`), one module per paper."""

from __future__ import annotations

import functools
import re
import types

from .._validate import PvtolInputError, _show
from .base import LAW_SIG, OUT_OF_DOMAIN, Controller
from .bounded import BoundedController
from .flatness import FlatnessController, FlatnessGains
from .hauser import HauserController, HauserGains
from .lqr import LQRController
from .olfati_saber import OlfatiSaberController, OlfatiSaberGains
from .paper import PaperController, PaperGains
from .paper_eps import PaperEpsController
from .python import PythonController
from .teel import TeelController

#: controller classes by name, as accepted by ``simulate(controller=...)`` and the CLI
REGISTRY: dict[str, type[Controller]] = {"paper": PaperController}
REGISTRY["paper-eps"] = PaperEpsController
REGISTRY["lqr"] = LQRController
REGISTRY["olfati-saber"] = OlfatiSaberController
REGISTRY["hauser"] = HauserController
REGISTRY["flatness"] = FlatnessController
REGISTRY["teel"] = TeelController
REGISTRY["bounded"] = BoundedController


#: the names of the controllers that come with pvtol: `register` refuses them unless replace=True
BUILTIN = frozenset(REGISTRY)
#: the entry-point group in which an installed package names its controllers (see `register`)
ENTRY_POINT_GROUP = "pvtol.controllers"
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


@functools.cache
def _default(name: str) -> Controller:
    """The controller with its default options (controllers are frozen, so one serves all)."""
    return _build(name, REGISTRY[name], {})


def _build(name: str, factory, options: dict) -> Controller:
    """factory(**options), checked to be a Controller."""
    try:
        out = factory(**options)
    except PvtolInputError:
        raise
    except TypeError as exc:  # an unknown option
        raise PvtolInputError(f"controller {name!r}: {exc}") from None
    if not isinstance(out, Controller):
        raise PvtolInputError(
            f"controller {name!r}: its factory returned {_show(out)}, not a "
            "pvtol.controllers.Controller; register a Controller subclass or a function "
            "returning one"
        )
    return out


def _interface_problem(cls: type) -> str | None:
    """What a class lacks of the Controller interface (None: nothing)."""
    if not issubclass(cls, Controller):
        return "it does not subclass pvtol.controllers.Controller"
    if getattr(cls, "law", None) is None:
        return "it has no compiled law (a class attribute law = staticmethod(fn), fn compiled with LAW_SIG)"
    for method in ("params_array", "to_dict"):
        if getattr(cls, method) is getattr(Controller, method):
            return f"it does not define {method}()"
    return None


def register(name: str, cls_or_factory=None, *, replace: bool = False):
    """Register a controller under a name, for ``make``, ``simulate(controller=name)``, the analyses
    and the command line (``--controller NAME``, ``--controllers A,B``).

    An installed package can name its controllers in the entry-point group ``pvtol.controllers``
    (``mine = "mypackage.control:Mine"``): `make` loads such an entry point the first time its name
    is asked for, and `available` lists it. The command line imports a module that registers with
    ``pvtol --plugin MODULE COMMAND ...``.

    Parameters
    ----------
    name : str
        The name: letters, digits and ``_ . + -``, starting with a letter or digit.
    cls_or_factory : type or callable, optional
        A subclass of ``Controller`` (with its compiled ``law``, ``params_array()`` and ``to_dict()``),
        or a function that takes the controller's options as keywords and returns a ``Controller``
        (checked when it is called). The analyses that design on a nominal model pass ``model=``
        (``pvtol compare``, ``pvtol sweep g_nominal``). Omitted: ``register`` returns a decorator.
    replace : bool
        Allow a name that is already registered (a built-in one included) to be replaced.

    Returns
    -------
    type or callable
        cls_or_factory, as given (or, without it, a decorator that registers and returns its argument).

    Raises
    ------
    PvtolInputError
        If the name is not a string of that form, is taken (unless replace=True), or the class does
        not meet the Controller interface, or cls_or_factory is not callable.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise PvtolInputError(
            f"register: name must be letters, digits and _ . + - (starting with a letter or digit), "
            f"got {_show(name)}; e.g. 'my-law'"
        )
    if cls_or_factory is None:
        return lambda obj: register(name, obj, replace=replace)
    if name in REGISTRY and not replace:
        whose = "a built-in controller" if name in BUILTIN else f"{_show(REGISTRY[name])}"
        raise PvtolInputError(
            f"register: the name {name!r} is taken by {whose}; choose another name, or pass replace=True to replace it"
        )
    if isinstance(cls_or_factory, type):
        why = _interface_problem(cls_or_factory)
        if why:
            raise PvtolInputError(
                f"register: {cls_or_factory.__name__} cannot be controller {name!r}: {why} "
                "(see docs/guides/own-controller.md)"
            )
    elif isinstance(cls_or_factory, Controller) or not callable(cls_or_factory):
        raise PvtolInputError(
            f"register: give a Controller subclass or a function returning a Controller, got {_show(cls_or_factory)}"
        )
    REGISTRY[name] = cls_or_factory
    _default.cache_clear()
    return cls_or_factory


def unregister(name: str) -> None:
    """Remove a controller that `register` added.

    Parameters
    ----------
    name : str
        A registered name that is not a built-in one.

    Raises
    ------
    PvtolInputError
        If the name is not registered or is a built-in controller's.
    """
    if name in BUILTIN:
        raise PvtolInputError(f"unregister: {name!r} is a built-in controller; register(..., replace=True) replaces it")
    if not isinstance(name, str) or name not in REGISTRY:
        raise PvtolInputError(
            f"unregister: no controller {_show(name)} is registered; registered: {', '.join(sorted(REGISTRY))}"
        )
    del REGISTRY[name]
    _default.cache_clear()


@functools.cache
def _entry_points() -> dict:
    """The entry points of group ENTRY_POINT_GROUP by name (nothing is imported; read once a process:
    the installed packages do not change under a running program)."""
    from importlib.metadata import entry_points

    try:
        return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}
    except Exception:
        return {}


def _load(name: str) -> bool:
    """Load the entry point of that name, if one is installed, and register what it gives."""
    ep = _entry_points().get(name)
    if ep is None:
        return False
    try:
        obj = ep.load()
    except Exception as exc:
        raise PvtolInputError(
            f"controller {name!r}: its entry point {ep.value!r} (group {ENTRY_POINT_GROUP}) failed "
            f"to load: {type(exc).__name__}: {exc}"
        ) from None
    if name not in REGISTRY:  # a module that registers itself on import leaves nothing more to do
        if isinstance(obj, types.ModuleType):
            raise PvtolInputError(
                f"controller {name!r}: its entry point {ep.value!r} is a module that does not "
                f"register {name!r}; point it at the class (module:Class)"
            )
        register(name, obj)
    return True


def available() -> list[str]:
    """The names of the registered controllers, sorted.

    They are what `make`, ``simulate(controller=...)`` and ``--controller`` accept: the built-in
    ones, those given to `register`, and those that installed packages name in the entry-point
    group ``pvtol.controllers`` (loaded when first made). Takes nothing and raises nothing.

    Returns
    -------
    list of str
        The names.
    """
    return sorted(set(REGISTRY) | set(_entry_points()))


def make(name_or_controller, **options) -> Controller:
    """A controller object from a name (with its options) or an existing controller.

    Parameters
    ----------
    name_or_controller : str, Controller or callable
        A registered name (see `available`), a Controller (returned as it is; no options), or a
        Python function ``fn(t, state) -> (u1, u2)`` (wrapped in a `PythonController`).
    **options
        The options of the named controller's constructor.

    Returns
    -------
    Controller
        The controller.

    Raises
    ------
    PvtolInputError
        For an unknown name (listing the valid ones), an unknown or invalid option, or options
        given with a Controller object.
    """
    if isinstance(name_or_controller, Controller):
        if options:
            raise PvtolInputError("controller options go to the controller's constructor, not with an object")
        return name_or_controller
    if callable(name_or_controller) and not isinstance(name_or_controller, str):
        cls, label = PythonController, str(getattr(name_or_controller, "__name__", "python"))
        options = {"fn": name_or_controller, "label": label, **options}
    elif not isinstance(name_or_controller, str) or (
        name_or_controller not in REGISTRY and not _load(name_or_controller)
    ):
        raise PvtolInputError(f"unknown controller {_show(name_or_controller)}; valid: {', '.join(available())}")
    elif not options:
        return _default(name_or_controller)
    else:
        cls, label = REGISTRY[name_or_controller], name_or_controller
    return _build(label, cls, options)


__all__ = ["LAW_SIG", "OUT_OF_DOMAIN", "Controller", "PaperController", "PaperGains", "PythonController", "REGISTRY"]
__all__ += ["available", "make"]
__all__ += ["BUILTIN", "ENTRY_POINT_GROUP", "register", "unregister"]
__all__ += ["FlatnessController", "FlatnessGains", "HauserController", "HauserGains"]
__all__ += ["LQRController", "OlfatiSaberController", "OlfatiSaberGains", "PaperEpsController"]
__all__ += ["BoundedController", "TeelController"]
