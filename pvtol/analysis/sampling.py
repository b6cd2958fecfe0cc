"""Boxes of initial states and the scrambled Sobol samples drawn in them, for every analysis that samples.

A `Box` holds one (low, high) range per state, in the order of ``pvtol.model.STATE_NAMES``
(x, y, θ, ẋ, ẏ, θ̇), validated when it is made: six finite pairs with low ≤ high. `as_box` makes
one from a Box, a dict state name → (low, high) (the states it does not name taken from a base
box) or a sequence of six pairs; `parse_box` from the command line's ``NAME=LOW:HIGH,...``.
`check_box` adds what Theorem 1 and the law need: every range non-empty, θ strictly inside
(−π/2, π/2).

`sobol_states` (n, box, seed) gives the first n points of the scrambled Sobol sequence of
``scipy.stats.qmc.Sobol(d=6, scramble=True, seed=seed)`` (the very numbers, computed by
``pvtol.analysis._sobol`` without importing scipy.stats, a slow import), scaled to
the box as ``low + u (high − low)``, the arithmetic of ``scipy.stats.qmc.scale``. That function is
not called: it imports scipy.stats and refuses a range with low = high, which a box may have (a
state held fixed). `sobol_block` gives rows start … start + count − 1 of the same sample, so that
a run drawing its sample chunk by chunk sees the same states.

θ is clipped into the box after scaling (the theorem's sample must stay inside the law's domain
|θ| < π/2). The clip changes no point, so the sweep's and the comparison's samples, which are
the plain ``low + u (high − low)``, are the same numbers: a coordinate u is at most 1 − 2⁻³⁰, so
the scaled value stays below high by about 2⁻³⁰ (high − low), far more than the rounding of the
product and the sum, and never below low (u ≥ 0). tests/test_sampling.py checks each analysis's
sample against its own formula bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validate import PvtolInputError, finite_array, finite_float, items, number_text, whole_number
from ..model import N_STATES, STATE_NAMES
from ._sobol import MAX_POINTS, scrambled_sobol

HALF_PI = math.pi / 2
#: distance of THEOREM_BOX's θ range from the law's singularity at ±π/2
THETA_MARGIN = 1e-3
#: the box of the theorem and Lyapunov runs, per state name: (low, high)
THEOREM_BOX = {
    "x": (-10.0, 10.0),
    "y": (-10.0, 10.0),
    "theta": (-(HALF_PI - THETA_MARGIN), HALF_PI - THETA_MARGIN),
    "x_dot": (-5.0, 5.0),
    "y_dot": (-5.0, 5.0),
    "theta_dot": (-5.0, 5.0),
}
#: the box of the sweep and the comparison (the benchmark's), one (low, high) pair per state
BENCHMARK_BOX = ((-5.0, 5.0), (-5.0, 5.0), (-math.pi / 3, math.pi / 3), (-3.0, 3.0), (-3.0, 3.0), (-1.0, 1.0))


@dataclass(frozen=True)
class Box:
    """Six (low, high) ranges of initial states, one per state of ``STATE_NAMES``.

    Parameters
    ----------
    low, high : sequence of float
        Six finite numbers each, low[k] <= high[k] (a range with low = high holds that state fixed).

    Raises
    ------
    PvtolInputError
        If a bound is not finite, there are not six of each, or a low exceeds its high.
    """

    low: tuple[float, ...]
    high: tuple[float, ...]

    def __post_init__(self):
        pairs = (
            np.stack(
                [finite_array("box low", self.low, ndim=(1,)), finite_array("box high", self.high, ndim=(1,))], axis=1
            )
            if np.shape(self.low) == np.shape(self.high)
            else None
        )
        if pairs is None or pairs.shape != (N_STATES, 2) or np.any(pairs[:, 0] > pairs[:, 1]):
            raise PvtolInputError(
                f"box must be 6 (lo, hi) pairs with lo <= hi, got low {list(self.low)}, high {list(self.high)}"
            )
        object.__setattr__(self, "low", tuple(float(v) for v in pairs[:, 0]))
        object.__setattr__(self, "high", tuple(float(v) for v in pairs[:, 1]))

    @classmethod
    def from_pairs(cls, pairs, *, name: str = "box") -> Box:
        """A box from six (low, high) pairs in state order.

        Parameters
        ----------
        pairs : array_like, shape (6, 2)
            The ranges of x, y, θ, ẋ, ẏ, θ̇.
        name : str
            The argument's name in error messages.

        Returns
        -------
        Box

        Raises
        ------
        PvtolInputError
            If pairs is not six finite (low, high) pairs with low <= high.
        """
        box = finite_array(name, pairs, ndim=(2,))
        if box.shape != (N_STATES, 2) or np.any(box[:, 0] > box[:, 1]):
            raise PvtolInputError(f"{name} must be 6 (lo, hi) pairs with lo <= hi, got {box.tolist()}")
        return cls(tuple(box[:, 0]), tuple(box[:, 1]))

    @classmethod
    def from_dict(cls, ranges: Mapping, *, base=THEOREM_BOX, option: str = "box") -> Box:
        """A box from a dict state name → (low, high); the states it does not name from ``base``.

        Parameters
        ----------
        ranges : dict
            State names (``STATE_NAMES``) → (low, high), finite, low < high.
        base : Box or dict
            The ranges of the states not named (default THEOREM_BOX).
        option : str
            The argument's name in error messages (``--box`` on the command line).

        Returns
        -------
        Box

        Raises
        ------
        PvtolInputError
            For an unknown state name, a range that is not a pair of finite numbers, or an empty range.
        """
        if not isinstance(ranges, Mapping):
            raise PvtolInputError(f"{option} must be a dict state name -> (low, high); got {type(ranges).__name__}")
        unknown = sorted(set(ranges) - set(STATE_NAMES), key=str)
        if unknown:
            raise PvtolInputError(
                f"{option}: unknown state(s) {', '.join(map(str, unknown))}; valid: {', '.join(STATE_NAMES)}"
            )
        fallback = base.as_dict() if isinstance(base, Box) else dict(base)  # the base's pairs are checked below
        low, high = [], []
        for name in STATE_NAMES:
            lo, hi = items(f"{option} {name}", ranges.get(name, fallback[name]), 2, "a (low, high) pair")
            lo = finite_float(f"{option} {name} low", lo)
            hi = finite_float(f"{option} {name} high", hi)
            if not lo < hi:
                raise PvtolInputError(f"{option}: {name} range {lo}:{hi} is empty; give LOW < HIGH")
            low.append(lo)
            high.append(hi)
        return cls(tuple(low), tuple(high))

    def pairs(self) -> tuple[tuple[float, float], ...]:
        """The six (low, high) pairs in state order.

        Returns
        -------
        tuple of (float, float)
        """
        return tuple(zip(self.low, self.high))

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """The ranges by state name, in state order.

        Returns
        -------
        dict
            State name → (low, high).
        """
        return dict(zip(STATE_NAMES, self.pairs()))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The lows and the highs as float64 arrays (6,).

        Returns
        -------
        (ndarray, ndarray)
        """
        return np.array(self.low), np.array(self.high)

    def text(self) -> str:
        """The box as the command line writes it: ``x=-10:10,y=...``.

        Returns
        -------
        str
        """
        return box_text(self.as_dict())

    def scale(self, u: np.ndarray) -> np.ndarray:
        """Points u of the unit cube (n, 6) mapped to the box: low + u (high − low), θ clipped into
        the box's θ range (which changes no point of a Sobol sample: see the module docstring).

        Parameters
        ----------
        u : ndarray, shape (n, 6)
            Points in [0, 1).

        Returns
        -------
        ndarray, shape (n, 6)
            Raises nothing for such points.
        """
        lo, hi = self.bounds()
        X = lo + u * (hi - lo)
        X[:, 2] = np.clip(X[:, 2], lo[2], hi[2])
        return X


def as_box(value, *, base=THEOREM_BOX, option: str = "box") -> Box:
    """A `Box` from a Box, a dict state name → (low, high) or six (low, high) pairs.

    Parameters
    ----------
    value : Box, dict or array_like (6, 2)
        The box. A dict names some states; the others come from ``base``.
    base : Box or dict
        The ranges of the states a dict does not name (default THEOREM_BOX).
    option : str
        The argument's name in error messages.

    Returns
    -------
    Box

    Raises
    ------
    PvtolInputError
        If value is none of these or its ranges are invalid (see `Box`, `Box.from_dict`).
    """
    if isinstance(value, Box):
        return value
    if isinstance(value, Mapping):
        return Box.from_dict(value, base=base, option=option)
    if isinstance(value, (str, bytes)) or not (hasattr(value, "__len__") or hasattr(value, "__array__")):
        raise PvtolInputError(
            f"{option} must be a dict state name -> (low, high), a Box or six (low, high) pairs; "
            f"got {type(value).__name__}"
        )
    return Box.from_pairs(value, name=option)


def check_box(box, *, option: str = "box", base=THEOREM_BOX) -> Box:
    """A box valid for Theorem 1 and the paper's law: every range non-empty, |θ| < π/2 strictly.

    Parameters
    ----------
    box : Box, dict or array_like (6, 2)
        The box (see `as_box`; a dict's missing states from ``base``).
    option : str
        The argument's name in error messages.
    base : Box or dict
        The ranges of the states a dict does not name (default THEOREM_BOX).

    Returns
    -------
    Box

    Raises
    ------
    PvtolInputError
        If the box is invalid, a range is empty, or θ's range reaches ±π/2.
    """
    out = as_box(box, base=base, option=option)
    for name, (lo, hi) in out.as_dict().items():
        if not lo < hi:
            raise PvtolInputError(f"{option}: {name} range {lo}:{hi} is empty; give LOW < HIGH")
    lo, hi = out.as_dict()["theta"]
    if not (lo > -HALF_PI and hi < HALF_PI):
        raise PvtolInputError(
            f"{option}: theta range {lo}:{hi} must lie strictly inside (-pi/2, pi/2) = "
            f"(-{HALF_PI:.6f}, {HALF_PI:.6f}), the domain of Theorem 1 and of the law"
        )
    return out


def parse_box(text: str, *, option: str = "--box", base=THEOREM_BOX) -> Box:
    """``"x=-10:10,theta=-1.5:1.5"`` → ``base`` with those ranges replaced, checked by `check_box`.

    Parameters
    ----------
    text : str
        Comma-separated NAME=LOW:HIGH; LOW and HIGH are numbers or multiples of pi (``-pi/3``).
    option : str
        The option's name in error messages.
    base : Box or dict
        The box whose ranges the text replaces (default THEOREM_BOX).

    Returns
    -------
    Box

    Raises
    ------
    PvtolInputError
        If the text is empty or malformed, or the box is not valid for `check_box`.
    """
    box = base.as_dict() if isinstance(base, Box) else dict(base)
    if not isinstance(text, str) or not text.strip():
        raise PvtolInputError(f"{option}: empty; give NAME=LOW:HIGH pairs, e.g. x=-10:10,theta=-1.5:1.5")
    for part in text.split(","):
        name, sep, rng = part.strip().partition("=")
        name = name.strip()
        if not sep or name not in STATE_NAMES:
            raise PvtolInputError(
                f"{option}: {part.strip()!r} is not NAME=LOW:HIGH with NAME one of {', '.join(STATE_NAMES)}"
            )
        lo, sep, hi = rng.partition(":")
        if not sep:
            raise PvtolInputError(f"{option}: {part.strip()!r}: give the range as LOW:HIGH, e.g. {name}=-1:1")
        try:
            box[name] = (number_text(lo), number_text(hi))
        except ValueError:
            raise PvtolInputError(
                f"{option}: {part.strip()!r}: LOW and HIGH must be finite numbers or multiples of pi (e.g. -pi/3)"
            ) from None
    return check_box(box, option=option, base=base)


def box_text(box) -> str:
    """A box as the command line writes it: ``x=-10:10,y=-10:10,...`` (10 significant digits).

    Parameters
    ----------
    box : Box or dict
        The box.

    Returns
    -------
    str
        Raises nothing for a Box or a dict of pairs.
    """
    ranges = box.as_dict() if isinstance(box, Box) else box
    return ",".join(f"{k}={lo:.10g}:{hi:.10g}" for k, (lo, hi) in ranges.items())


def sobol_block(start: int, count: int, box, seed: int) -> np.ndarray:
    """Rows start … start + count − 1 of `sobol_states` (n, box, seed): the same numbers.

    Parameters
    ----------
    start, count : int
        The first row and the number of rows (start + count <= 2**30).
    box : Box, dict or array_like (6, 2)
        The box (see `as_box`).
    seed : int
        The seed of the scrambling.

    Returns
    -------
    ndarray, shape (count, 6)

    Raises
    ------
    PvtolInputError
        Past the 2**30 points of the sequence, or for an invalid box.
    """
    return as_box(box).scale(scrambled_sobol(N_STATES, seed, start, count))


def sobol_states(n: int, box, seed: int = 0) -> np.ndarray:
    """n initial states in a box: the first n points of a scrambled Sobol sequence, scaled.

    A prefix of a Sobol sequence is itself well spread; powers of 2 keep its balance properties
    exactly.

    Parameters
    ----------
    n : int
        Number of states, 0 … 2**30.
    box : Box, dict or array_like (6, 2)
        The box (see `as_box`).
    seed : int
        The seed of the scrambling (the seed of ``scipy.stats.qmc.Sobol``), >= 0.

    Returns
    -------
    ndarray, shape (n, 6)

    Raises
    ------
    PvtolInputError
        If n or seed is not a whole number in range, or the box is invalid.
    """
    n = whole_number("n", n, most=MAX_POINTS)
    seed = whole_number("seed", seed)
    return sobol_block(0, n, as_box(box), seed)


__all__ = [
    "BENCHMARK_BOX",
    "Box",
    "HALF_PI",
    "MAX_POINTS",
    "THEOREM_BOX",
    "THETA_MARGIN",
    "as_box",
    "box_text",
    "check_box",
    "parse_box",
    "sobol_block",
    "sobol_states",
]
