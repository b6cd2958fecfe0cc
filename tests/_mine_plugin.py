"""A module that registers a controller, as a user's plugin does (tests/test_registry.py imports it
with ``pvtol --plugin _mine_plugin``): the paper's law with faster x gains, under the name "mine"."""

from __future__ import annotations

from dataclasses import dataclass, field

import pvtol
from pvtol.controllers import PaperController, PaperGains


def _gains() -> PaperGains:
    return PaperGains(x=(3.0, 2.0))


@dataclass(frozen=True)
class Mine(PaperController):
    """The paper's law, x loop s² + 3s + 2."""

    gains: PaperGains = field(default_factory=_gains)
    name = "mine"


if "mine" not in pvtol.controllers.REGISTRY:
    pvtol.controllers.register("mine", Mine)
