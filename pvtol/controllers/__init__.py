"""Controllers: one interface (`Controller`), one module per paper."""

from __future__ import annotations

import functools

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


@functools.cache
def _default(name: str) -> Controller:
    """The controller with its default options (controllers are frozen, so one serves all)."""
    return REGISTRY[name]()


def available() -> list[str]:
    """The names of the registered controllers, sorted.

    They are what `make`, ``simulate(controller=...)`` and ``--controller`` accept. Takes nothing and
    raises nothing.

    Returns
    -------
    list of str
        The names.
    """
    return sorted(REGISTRY)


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
    elif not isinstance(name_or_controller, str) or name_or_controller not in REGISTRY:
        raise PvtolInputError(f"unknown controller {_show(name_or_controller)}; valid: {', '.join(available())}")
    elif not options:
        return _default(name_or_controller)
    else:
        cls, label = REGISTRY[name_or_controller], name_or_controller
    try:
        return cls(**options)
    except PvtolInputError:
        raise
    except TypeError as exc:  # an unknown option
        raise PvtolInputError(f"controller {label!r}: {exc}") from None


__all__ = ["LAW_SIG", "OUT_OF_DOMAIN", "Controller", "PaperController", "PaperGains", "PythonController", "REGISTRY", "available", "make"]
__all__ += ["FlatnessController", "FlatnessGains", "HauserController", "HauserGains"]
__all__ += ["LQRController", "OlfatiSaberController", "OlfatiSaberGains", "PaperEpsController"]
__all__ += ["BoundedController", "TeelController"]
