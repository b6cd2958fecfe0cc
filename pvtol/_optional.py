"""Optional dependencies: imported where they are used, never by ``import pvtol``.

Each optional ecosystem is an extra of the package (``pip install "pvtol[EXTRA]"``); a function
that needs one calls `require`, which imports it or says which extra to install.
"""

from __future__ import annotations

import importlib


def require(module: str, extra: str, purpose: str):
    """``import module``, or an ImportError that names ``purpose`` and the extra that provides it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"{purpose} needs the optional package {module!r}, which cannot be imported "
            f'({exc}); install it with: pip install "pvtol[{extra}]"'
        ) from None
