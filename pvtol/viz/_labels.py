"""The one notation of every figure: symbols and units of the states, inputs, ε, time and the
quantities the analyses plot. Every axis label, legend entry and title of ``pvtol.viz`` is built
from this table (``label``, ``symbol``), so ε and the states are written one way everywhere:
mathtext ``$x$, $y$, $\\theta$, $\\dot{x}$, $\\dot{y}$, $\\dot{\\theta}$, $u_1$, $u_2$, $\\varepsilon$, $t$``.

Units, written ``symbol [unit]``, in two systems:

``"normalized"`` (default; the paper's eq. (1), g = 1): L is the length unit, T = sqrt(L/g) the
time unit, so that the acceleration unit L/T² is g. The states are in x, y [L], θ [rad],
ẋ, ẏ [L/T], θ̇ [rad/T]; time t [T]; the thrust input u1 [L/T²] (thrust per mass: u1 = 1 is the
hover thrust, the weight); the rolling input u2 = θ̈ [rad/T²]; ε [1] (dimensionless: for an
aircraft of mass m, inertia J and arm r, ε = J/(m r L)). The paper's own figures use L = 1 with
no name; every number of the package is in these units unless said otherwise. Quantities that mix
units (the control effort, the Lyapunov function V and V̇) are marked ``[normalized]``.

``"si"``: x, y [m], θ [rad], ẋ, ẏ [m/s], θ̇ [rad/s], t [s], u1 → the thrust [N], u2 → the
rolling moment [N m], ε [1]. This is the labelling hook for results converted with
``pvtol.Aircraft``: the table only names units, it converts nothing, so a figure must be drawn
from SI data when labelled ``units="si"``. Quantities with no single SI unit have none here
(``unit(name, "si")`` is None and ``label(name, "si")`` refuses them).

Categorical axes (an outcome class, a case of the comparison) carry a name and no unit.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import choice

#: the unit systems a label can be written in
UNIT_SYSTEMS = ("normalized", "si")
_MIXED = "normalized"  # the normalized "unit" of a quantity that mixes units


@dataclass(frozen=True)
class Quantity:
    """A plotted quantity: its text (mathtext allowed), its unit in each system (None: none;
    "" : categorical, no unit) and a plain-words description."""

    text: str
    normalized: str | None
    si: str | None
    words: str


_U1 = ("L/T²", "N")
_U2 = ("rad/T²", "N m")

#: every quantity a figure of the package labels, by name
QUANTITIES: dict[str, Quantity] = {
    # the states, in the package's order (pvtol.model.STATE_NAMES)
    "x": Quantity(r"$x$", "L", "m", "horizontal position"),
    "y": Quantity(r"$y$", "L", "m", "altitude"),
    "theta": Quantity(r"$\theta$", "rad", "rad", "roll angle"),
    "x_dot": Quantity(r"$\dot{x}$", "L/T", "m/s", "horizontal velocity"),
    "y_dot": Quantity(r"$\dot{y}$", "L/T", "m/s", "vertical velocity"),
    "theta_dot": Quantity(r"$\dot{\theta}$", "rad/T", "rad/s", "roll rate"),
    # the inputs, time, the coupling
    "u1": Quantity(r"$u_1$", *_U1, "thrust"),
    "u2": Quantity(r"$u_2$", *_U2, "rolling moment"),
    "t": Quantity(r"$t$", "T", "s", "time"),
    "eps": Quantity(r"$\varepsilon$", "1", "1", "coupling ε"),
    # what the analyses plot
    "peak_u1": Quantity(r"peak $|u_1|$", *_U1, "largest |u1| along a trajectory"),
    "min_u1": Quantity(r"min $u_1$", *_U1, "lowest u1 along a trajectory"),
    "peak_u2": Quantity(r"peak $|u_2|$", *_U2, "largest |u2| along a trajectory"),
    "settling_time": Quantity(r"settling time $t_s$", "T", "s", "when ‖state‖ fell below the tolerance for good"),
    "converged_fraction": Quantity("converged fraction", "1", "1", "share of trajectories that converged"),
    "effort": Quantity(r"effort $\int \|u - u_{hover}\|^2 dt$", _MIXED, None, "control effort"),
    "delta": Quantity(r"$\pi/2 - |\theta_0|$", "rad", "rad", "distance of θ0 from the edge of the domain"),
    "re_lambda": Quantity(r"Re $\lambda$", "1/T", "1/s", "real part of an eigenvalue"),
    "im_lambda": Quantity(r"Im $\lambda$", "rad/T", "rad/s", "imaginary part of an eigenvalue"),
    "V": Quantity(r"$V = z^T P z + 2\int_t^\infty r_3^2$", _MIXED, None, "the Lyapunov function of section 4"),
    "V_dot": Quantity(r"$\dot{V}$", _MIXED, None, "its time derivative"),
    # the parameters pvtol sweep varies
    "gravity": Quantity(r"plant $g$", "L/T²", "m/s²", "the plant's gravity"),
    "g_nominal": Quantity(r"model $g_n$", "L/T²", "m/s²", "the gravity the law assumes"),
    "hold": Quantity(r"hold period $h$", "T", "s", "sample-and-hold period"),
    "u1_min": Quantity(r"$u_{1,\min}$", *_U1, "lower thrust limit"),
    "u1_max": Quantity(r"$u_{1,\max}$", *_U1, "upper thrust limit"),
    "u2_max": Quantity(r"$u_{2,\max}$", *_U2, "limit on |u2|"),
    "noise": Quantity(r"noise $\sigma$", "state units", "state units", "std of the measurement noise, per state"),
    "delay": Quantity(r"delay $\tau$", "T", "s", "input delay"),
    # categorical axes
    "outcome": Quantity("outcome", "", "", "outcome class of a trajectory"),
    "case": Quantity("case", "", "", "a case of the comparison suite"),
}


def _quantity(name: str) -> Quantity:
    return QUANTITIES[choice("name", name, QUANTITIES)]


def symbol(name: str) -> str:
    r"""The quantity's symbol or short text (mathtext), without unit: ``symbol("theta") == r"$\theta$"``.

    Parameters
    ----------
    name : str
        A quantity of the notation table.

    Returns
    -------
    str
        The text.

    Raises
    ------
    PvtolInputError
        For an unknown name.
    """
    return _quantity(name).text


def unit(name: str, units: str = "normalized") -> str | None:
    """The quantity's unit in a unit system.

    Parameters
    ----------
    name : str
        A quantity of the notation table.
    units : str
        "normalized" or "si".

    Returns
    -------
    str or None
        The unit text; "" for a categorical axis, None when the quantity has no single unit in that
        system.

    Raises
    ------
    PvtolInputError
        For an unknown name or unit system.
    """
    return getattr(_quantity(name), choice("units", units, UNIT_SYSTEMS))


def label(name: str, units: str = "normalized", *, prefix: str = "", suffix: str = "") -> str:
    r"""An axis label, ``symbol [unit]``: ``label("x_dot") == r"$\dot{x}$ [L/T]"``.

    ``label("u1", "si") == r"$u_1$ [N]"``; ``label("settling_time", prefix="median ")`` puts text
    before the symbol.

    Parameters
    ----------
    name : str
        A quantity of the notation table.
    units : str
        "normalized" or "si".
    prefix, suffix : str
        Text before and after the symbol.

    Returns
    -------
    str
        The label.

    Raises
    ------
    PvtolInputError
        For an unknown name or unit system.
    """
    from .._validate import PvtolInputError

    q, u = _quantity(name), unit(name, units)
    if u is None:
        raise PvtolInputError(
            f"name: {name!r} ({q.words}) has no single unit in units={units!r}; plot it in normalized units"
        )
    return f"{prefix}{q.text}{suffix}" + (f" [{u}]" if u else "")


def equals(name: str, value, fmt: str = "g") -> str:
    r"""``symbol = value`` for titles and legends: ``equals("eps", 0.3) == r"$\varepsilon$ = 0.3"``.

    Parameters
    ----------
    name : str
        A quantity of the notation table.
    value : float
        The number.
    fmt : str
        Its format spec.

    Returns
    -------
    str
        The text.

    Raises
    ------
    PvtolInputError
        For an unknown name.
    """
    return f"{symbol(name)} = {value:{fmt}}"


__all__ = ["QUANTITIES", "Quantity", "UNIT_SYSTEMS", "equals", "label", "symbol", "unit"]
