"""Reinforcement-learning environments (gymnasium; ``pip install "pvtol[gym]"``).

``import pvtol.envs`` registers ``"pvtol/Hover-v0"``:

    >>> import gymnasium, pvtol.envs
    >>> env = gymnasium.make("pvtol/Hover-v0", eps=0.3)                    # one aircraft
    >>> envs = gymnasium.make_vec("pvtol/Hover-v0", num_envs=4096)         # one compiled call per step

Without the import, ``gymnasium.make("pvtol.envs:pvtol/Hover-v0")`` imports this module itself
(gymnasium 1.x has no plugin entry points: it discovers third-party environments only by an
import). The task is described in `pvtol.envs.hover`.
"""

from __future__ import annotations

from .._optional import require

gymnasium = require("gymnasium", "gym", "pvtol.envs (the gymnasium environments)")

from ._core import HoverConfig  # noqa: E402 - after require(): a clear message when gymnasium is missing
from .hover import HoverEnv, HoverVectorEnv, paper_baseline, paper_policy  # noqa: E402

ENV_ID = "pvtol/Hover-v0"

if ENV_ID not in gymnasium.registry:
    # gymnasium's PassiveEnvChecker (which gymnasium.make adds unless disable_env_checker) breaks
    # the env's first step after a refused first reset; check_env covers its checks in the tests
    gymnasium.register(
        id=ENV_ID,
        entry_point="pvtol.envs.hover:HoverEnv",
        vector_entry_point="pvtol.envs.hover:HoverVectorEnv",
        disable_env_checker=True,
    )

__all__ = ["ENV_ID", "HoverConfig", "HoverEnv", "HoverVectorEnv", "paper_baseline", "paper_policy"]
