"""The aircraft drawn on a matplotlib Axes: body, thrust vector and rolling moment.

One drawing serves the animations (`pvtol.viz.animate`), the path plot
(`pvtol.viz.path`) and a gymnasium renderer: it is created once and moved with
`AircraftDrawing.update`, which changes the data of its artists in place (no artist is
created per frame), so it is cheap enough to call at every frame of an animation.

Convention (the paper's eq. (1), ẍ = −sin θ·u1 + ε cos θ·u2, ÿ = cos θ·u1 + ε sin θ·u2 − g,
θ̈ = u2), with x to the right and y up on the Axes:

- the wing runs along the body axis b = (cos θ, sin θ), from (x, y) − size·b to (x, y) + size·b,
  with a ducted fan at each tip and a small fuselage at (x, y); θ > 0 rolls the aircraft
  counter-clockwise (the right wing tip goes up);
- the thrust u1 acts along the body's normal n = (−sin θ, cos θ) (hence ẍ = −sin θ·u1: a positive
  θ tilts positive thrust towards −x). The arrow starts at (x, y) and ends at
  (x, y) + thrust_scale·u1·n: its length is proportional to |u1|, and a negative thrust (which the
  paper's law uses) points along −n, "down" through the belly;
- the rolling moment u2 is an arc of radius ``0.6·size`` about (x, y), centred on the direction −n
  (under the body), with an arrowhead at its end: it sweeps the signed angle moment_scale·u2, so it
  turns counter-clockwise for u2 > 0 (θ̈ = u2 > 0) and clockwise for u2 < 0; the sweep is capped
  just short of a full turn (`MAX_SWEEP`).

A state with a NaN (a trajectory that has ended) hides the whole drawing; ``u1=None`` /
``u2=None`` hide the thrust arrow / the moment arc alone.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError, _show, finite_float

#: the largest angle the moment arc sweeps (radians): just short of a full turn
MAX_SWEEP = 1.9 * math.pi
#: points on the moment arc
_ARC_POINTS = 48
#: the fuselage (an ellipse) and a fan (a rectangle), in units of size, in the body frame (along b, along n)
_FUSELAGE = np.stack([0.22 * np.cos(np.linspace(0, 2 * np.pi, 25)), 0.13 * np.sin(np.linspace(0, 2 * np.pi, 25))], 1)
_FAN = np.array([[-0.12, -0.1], [0.12, -0.1], [0.12, 0.22], [-0.12, 0.22]])
#: radius of the moment arc and length of an arrowhead, in units of size
ARC_RADIUS = 0.6
HEAD_LENGTH = 0.22


def _rotate(points: np.ndarray, theta: float) -> np.ndarray:
    """Body-frame points (along b, along n) as Axes offsets for the roll angle theta."""
    c, s = math.cos(theta), math.sin(theta)
    return points @ np.array([[c, s], [-s, c]])


def _head(tip: np.ndarray, direction: np.ndarray, length: float) -> np.ndarray:
    """A triangular arrowhead with its point at tip, pointing along the unit vector direction."""
    normal = np.array([-direction[1], direction[0]])
    base = tip - length * direction
    return np.array([tip, base + 0.45 * length * normal, base - 0.45 * length * normal])


class AircraftDrawing:
    """The aircraft on ``ax``: wing with two ducted fans and a fuselage, thrust arrow, moment arc.

    See the module's docstring for the convention. `update` moves the drawing and returns
    its artists (for blitting); `artists` lists them; `remove` takes them off the Axes.

    Parameters
    ----------
    ax
        a matplotlib Axes (x to the right, y up; give it an equal aspect for a true picture).
    size
        the wing's half-span, in the Axes' data units (> 0).
    color
        any matplotlib colour; default: the Axes' next colour of its property cycle.
    label
        legend label (carried by the wing line).
    thrust_scale
        arrow length per unit of u1 (data units; default ``size``, so that the hover thrust g = 1
        draws an arrow as long as the half-span).
    moment_scale
        arc angle per unit of u2 (radians; default π/4: |u2| = 1 sweeps 45°), capped at MAX_SWEEP.
    zorder
        drawing order of the body (the arrows are drawn just above it).

    Raises
    ------
    PvtolInputError
        For a size or scale that is not a finite positive number.
    """

    def __init__(
        self,
        ax,
        *,
        size: float = 1.0,
        color=None,
        label: str | None = None,
        thrust_scale: float | None = None,
        moment_scale: float | None = None,
        zorder: float = 3.0,
    ):
        from matplotlib.axes import Axes
        from matplotlib.patches import Polygon

        if not isinstance(ax, Axes):
            raise PvtolInputError(f"ax must be a matplotlib Axes, got {_show(ax)}")
        self.ax = ax
        self.size = finite_float("size", size, positive=True)
        self.thrust_scale = (
            self.size if thrust_scale is None else finite_float("thrust_scale", thrust_scale, nonnegative=True)
        )
        self.moment_scale = (
            math.pi / 4 if moment_scale is None else finite_float("moment_scale", moment_scale, nonnegative=True)
        )
        z = finite_float("zorder", zorder)
        kw = {} if color is None else {"color": color}
        (self.wing,) = ax.plot([], [], linewidth=2.5, solid_capstyle="round", label=label, zorder=z, **kw)
        self.color = self.wing.get_color()
        patch = {"closed": True, "facecolor": self.color, "edgecolor": self.color, "zorder": z}
        self.fuselage = ax.add_patch(Polygon(np.zeros((3, 2)), **patch))
        self.fans = [
            ax.add_patch(Polygon(np.zeros((4, 2)), **{**patch, "facecolor": "white", "linewidth": 1.5}))
            for _ in range(2)
        ]
        (self.thrust,) = ax.plot([], [], color=self.color, linewidth=1.8, zorder=z + 0.1)
        self.thrust_head = ax.add_patch(Polygon(np.zeros((3, 2)), **{**patch, "zorder": z + 0.1}))
        (self.moment,) = ax.plot([], [], color=self.color, linewidth=1.2, linestyle="-", zorder=z + 0.1, alpha=0.8)
        self.moment_head = ax.add_patch(Polygon(np.zeros((3, 2)), **{**patch, "zorder": z + 0.1, "alpha": 0.8}))
        #: the last state drawn and the signed geometry it gave (None until update, or while hidden)
        self.state: tuple | None = None
        self.thrust_vector: np.ndarray | None = None
        self.moment_sweep: float | None = None
        for artist in self.artists:
            artist.set_visible(False)

    @property
    def artists(self) -> list:
        """Every artist of the drawing: wing, fuselage, fans, thrust arrow, moment arc."""
        return [self.wing, self.fuselage, *self.fans, self.thrust, self.thrust_head, self.moment, self.moment_head]

    def update(self, x: float, y: float, theta: float, u1: float | None = None, u2: float | None = None) -> list:
        """Draw the aircraft at (x, y) rolled by theta, with thrust u1 and moment u2.

        A NaN anywhere in (x, y, theta) hides the drawing.

        Parameters
        ----------
        x, y : float
            The position.
        theta : float
            The attitude θ.
        u1, u2 : float, optional
            The thrust and the rolling moment; None: not drawn.

        Returns
        -------
        list
            `artists` (for blitting).
        """
        x, y, theta = (float(v) for v in (x, y, theta))
        if not all(math.isfinite(v) for v in (x, y, theta)):
            self.hide()
            return self.artists
        s = self.size
        centre = np.array([x, y])
        b = np.array([math.cos(theta), math.sin(theta)])
        n = np.array([-b[1], b[0]])
        self.wing.set_data([x - s * b[0], x + s * b[0]], [y - s * b[1], y + s * b[1]])
        self.fuselage.set_xy(centre + _rotate(s * _FUSELAGE, theta))
        for fan, side in zip(self.fans, (-1.0, 1.0)):
            fan.set_xy(centre + side * s * b + _rotate(s * _FAN, theta))
        for artist in (self.wing, self.fuselage, *self.fans):
            artist.set_visible(True)
        self.state = (x, y, theta)
        self._draw_thrust(centre, n, u1)
        self._draw_moment(centre, theta, u2)
        return self.artists

    def hide(self) -> list:
        """Hide the whole drawing (a trajectory that has ended)."""
        for artist in self.artists:
            artist.set_visible(False)
        self.state = self.thrust_vector = self.moment_sweep = None
        return self.artists

    def remove(self) -> None:
        """Take the drawing off its Axes."""
        for artist in self.artists:
            artist.remove()

    def _draw_thrust(self, centre, n, u1) -> None:
        u1 = None if u1 is None else float(u1)
        if u1 is None or not math.isfinite(u1) or u1 == 0.0 or self.thrust_scale == 0.0:
            self.thrust.set_visible(False)
            self.thrust_head.set_visible(False)
            self.thrust_vector = None if u1 is None or not math.isfinite(u1) else np.zeros(2)
            return
        vector = self.thrust_scale * u1 * n
        tip = centre + vector
        length = float(np.hypot(*vector))
        head = min(HEAD_LENGTH * self.size, 0.5 * length)
        direction = vector / length
        self.thrust.set_data(
            [centre[0], tip[0] - 0.5 * head * direction[0]], [centre[1], tip[1] - 0.5 * head * direction[1]]
        )
        self.thrust_head.set_xy(_head(tip, direction, head))
        self.thrust.set_visible(True)
        self.thrust_head.set_visible(True)
        self.thrust_vector = vector

    def _draw_moment(self, centre, theta, u2) -> None:
        u2 = None if u2 is None else float(u2)
        if u2 is None or not math.isfinite(u2) or u2 == 0.0 or self.moment_scale == 0.0:
            self.moment.set_visible(False)
            self.moment_head.set_visible(False)
            self.moment_sweep = None if u2 is None or not math.isfinite(u2) else 0.0
            return
        sweep = math.copysign(min(self.moment_scale * abs(u2), MAX_SWEEP), u2)
        r = ARC_RADIUS * self.size
        mid = theta - math.pi / 2  # the direction -n, under the body
        phi = mid + np.linspace(-sweep / 2, sweep / 2, _ARC_POINTS)
        self.moment.set_data(centre[0] + r * np.cos(phi), centre[1] + r * np.sin(phi))
        end = phi[-1]
        tangent = math.copysign(1.0, sweep) * np.array([-math.sin(end), math.cos(end)])
        tip = centre + r * np.array([math.cos(end), math.sin(end)])
        self.moment_head.set_xy(
            _head(tip + 0.5 * HEAD_LENGTH * self.size * tangent, tangent, min(HEAD_LENGTH * self.size, r * abs(sweep)))
        )
        self.moment.set_visible(True)
        self.moment_head.set_visible(True)
        self.moment_sweep = sweep
