"""Animations of the aircraft: one or more runs, overlaid or side by side, as GIF, MP4 or HTML.

`animate` returns an `Animation`: a matplotlib ``FuncAnimation`` with the frame
times it shows, ``save(path)`` choosing the writer by the file's suffix, and ``_repr_html_`` so
that a notebook shows it inline. ``SimulationResult.animate(**kw)`` calls `animate`.

Time: frame k shows the simulation at ``t_start + k * speed / fps``; played at ``fps`` frames per
second, one second of the video is ``speed`` time units of the simulation. The states between
the result's samples are interpolated (cubic Hermite in x, y, θ with the velocities the state
carries), so a coarse output grid still animates smoothly. A run that ended before the others
(converged early, diverged, left the controller's domain: its samples are NaN afterwards) is held
at its last known state, drawn faded with its status written beside it, its inputs no longer drawn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._validate import PvtolInputError, _show, choice, finite_float, items, label, real_float, whole_number
from ._labels import label as axis_label
from ._runs import common_title, default_size, extent, input_scales, interpolate, runs
from .aircraft import AircraftDrawing

LAYOUTS = ("overlay", "side-by-side")
#: the files Animation.save writes, by suffix
ANIMATION_FORMATS = (".gif", ".mp4", ".html")
#: the most frames an animation has unless max_frames says otherwise
DEFAULT_MAX_FRAMES = 600
#: side-by-side: at most this many Axes per row
MAX_COLUMNS = 4
#: alpha of a run that has ended
ENDED_ALPHA = 0.35
#: the resolutions save() accepts (dots per inch): a frame of a few pixels up to one of hundreds of megapixels
DPI_RANGE = (10.0, 1000.0)
#: the frame rates animate() accepts (frames per second of the video)
FPS_RANGE = (0.1, 1000.0)
#: the speeds animate() accepts (simulation time per second of video)
SPEED_RANGE = (1e-6, 1e6)
#: the largest .html file save() writes, in MB (matplotlib drops the frames beyond it; its default for
#: notebooks, to_html, is 20 MB)
HTML_EMBED_LIMIT_MB = 500.0


def check_format(suffix: str) -> str:
    """The animation format of a file suffix (.gif, .mp4, .html; any case), refused with the fix for
    another suffix, or for .mp4 when matplotlib finds no ffmpeg. Returns the suffix in lower case."""
    from matplotlib import animation as manim

    suffix = str(suffix).lower()
    if suffix not in ANIMATION_FORMATS:
        raise PvtolInputError(
            f"cannot tell the animation format of a file ending in {_show(suffix)}; give a "
            f"name ending in {', '.join(ANIMATION_FORMATS)}"
        )
    if suffix == ".mp4" and not manim.writers.is_available("ffmpeg"):
        raise PvtolInputError(
            "cannot write .mp4: matplotlib finds no ffmpeg on this machine; install ffmpeg, or "
            "write a .gif or an .html instead"
        )
    return suffix


def check_dpi(dpi) -> float:
    """A resolution in DPI_RANGE (dots per inch of the frames)."""
    dpi = finite_float("dpi", dpi, positive=True)
    if not DPI_RANGE[0] <= dpi <= DPI_RANGE[1]:
        raise PvtolInputError(
            f"{label('dpi')} must be in [{DPI_RANGE[0]:g}, {DPI_RANGE[1]:g}] (dots per inch of the frames), got {dpi:g}"
        )
    return dpi


def _in_range(name: str, value, bounds: tuple[float, float], what: str) -> float:
    """A finite number in bounds, refused with a message naming the argument."""
    value = finite_float(name, value, positive=True)
    if not bounds[0] <= value <= bounds[1]:
        raise PvtolInputError(f"{label(name)} must be in [{bounds[0]:g}, {bounds[1]:g}] ({what}), got {value:g}")
    return value


def check_fps(fps) -> float:
    """A frame rate in FPS_RANGE (frames per second of the video)."""
    return _in_range("fps", fps, FPS_RANGE, "frames per second of the video")


def check_speed(speed) -> float:
    """A speed in SPEED_RANGE (simulation time per second of video)."""
    return _in_range("speed", speed, SPEED_RANGE, "simulation time per second of video")


def writer(suffix: str, fps: float):
    """The matplotlib writer for a file suffix: .gif PillowWriter (pillow comes with matplotlib),
    .mp4 FFMpegWriter (needs ffmpeg), .html HTMLWriter with the frames embedded."""
    from matplotlib import animation as manim

    suffix = check_format(suffix)
    if suffix == ".gif":
        return manim.PillowWriter(fps=fps)
    if suffix == ".mp4":
        return manim.FFMpegWriter(fps=fps)
    return manim.HTMLWriter(fps=fps, embed_frames=True, default_mode="loop", embed_limit=HTML_EMBED_LIMIT_MB)


def frame_times(t_start: float, t_stop: float, fps: float, speed: float, max_frames: int) -> tuple[np.ndarray, float]:
    """The simulation times of the frames, and the speed they use: frames 1/fps apart in the
    video, speed/fps apart in the simulation, the first at t_start, none after t_stop; when
    that would make more than max_frames frames, the speed is raised so that max_frames frames
    span t_start ... t_stop."""
    span = t_stop - t_start
    count = span / (speed / fps) * (1 + 1e-12) + 1  # inf when it overflows
    if count <= max_frames:
        return np.minimum(t_start + (speed / fps) * np.arange(int(count)), t_stop), speed
    if max_frames == 1:
        return np.array([t_start]), speed
    times = t_start + span * (np.arange(max_frames) / (max_frames - 1))
    return np.minimum(times, t_stop), span / (max_frames - 1) * fps


class Animation:
    """An animation of runs of the aircraft, made by `animate` (not by hand).

    Attributes: ``figure``, ``animation`` (the matplotlib ``FuncAnimation``), ``times`` (the
    simulation time of each frame), ``fps``, ``speed`` (simulation time per second of video),
    ``runs`` (what is drawn: label, samples, controller, ε, status), ``drawings`` (one
    `pvtol.viz.aircraft.AircraftDrawing` per run) and ``trails`` (one LineCollection per run).
    ``save`` raises PvtolInputError for an unknown format, a dpi that is not positive or an
    unwritable path.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure the frames are drawn on.
    run_axes : list of matplotlib.axes.Axes
        The Axes of each run.
    rs : list
        The runs (label, samples, controller, ε, status), as `animate` prepares them.
    times : ndarray
        The simulation time of each frame.
    fps : float
        Frames per second of the video.
    speed : float
        Simulation time per second of video.
    trail : float
        How much of the path trails the aircraft, in simulation time.
    inputs : bool
        Whether the thrust vector and the rolling moment are drawn.
    title : str
        The fixed part of the title.
    title_artist : matplotlib.text.Text
        The title's artist (the time is added to it at each frame).
    size : float
        The aircraft's half-span in data units.
    """

    def __init__(self, figure, run_axes, rs, times, *, fps, speed, trail, inputs, title, title_artist, size):
        from matplotlib.collections import LineCollection

        self.figure, self.runs, self.times = figure, rs, times
        self.axes = list(dict.fromkeys(run_axes))
        self.fps, self.speed, self.trail = fps, speed, trail
        self._inputs, self._title, self._title_artist = inputs, title, title_artist
        interp = [interpolate(r, times) for r in rs]
        #: per run and frame: the drawn states (n_runs, n_frames, 6), inputs (.., 2), past the run's end
        self.frame_states = np.stack([s for s, _, _ in interp])
        self.frame_inputs = np.stack([u for _, u, _ in interp])
        self.frame_ended = np.stack([e for _, _, e in interp])
        thrust, moment = input_scales(rs, size)
        self.drawings, self.trails, self.notes = [], [], []
        for i, (run, ax) in enumerate(zip(rs, run_axes)):
            color = f"C{i % 10}"
            trail_lines = LineCollection([], colors=color, linewidths=1.5, zorder=2, capstyle="round")
            ax.add_collection(trail_lines)
            self.trails.append(trail_lines)
            self.drawings.append(
                AircraftDrawing(
                    ax, size=size, color=color, label=run.label, thrust_scale=thrust, moment_scale=moment, zorder=3
                )
            )
            self.notes.append(
                ax.text(
                    0,
                    0,
                    run.status.replace("_", " "),
                    color=color,
                    fontsize="small",
                    ha="left",
                    va="bottom",
                    visible=False,
                    zorder=4,
                )
            )
        self.draw_frame(0)
        self._animation = None

    @property
    def animation(self):
        """The matplotlib FuncAnimation (made on first use: matplotlib warns about one that is
        dropped unrendered, which an Animation only looked at, never saved, would be)."""
        from matplotlib.animation import FuncAnimation

        if self._animation is None:
            self._animation = FuncAnimation(
                self.figure,
                self.draw_frame,
                frames=self.n_frames,
                init_func=lambda: [],
                interval=1000.0 / self.fps,
                blit=False,
                repeat=True,
            )
        return self._animation

    @property
    def n_frames(self) -> int:
        return len(self.times)

    @property
    def title(self) -> str:
        """The title of the frame drawn last (the time included)."""
        return self._title_artist.get_text()

    def draw_frame(self, k: int) -> list:
        """Draw a frame on the figure.

        Parameters
        ----------
        k : int
            The frame, 0 <= k < n_frames.

        Returns
        -------
        list
            The artists that changed.
        """
        from matplotlib.colors import to_rgba

        k = whole_number("frame", k, most=self.n_frames - 1)
        t = self.times[k]
        changed = []
        first = 0 if math.isinf(self.trail) else int(np.searchsorted(self.times, t - self.trail * (1 + 1e-12)))
        for i, (drawing, trail, note) in enumerate(zip(self.drawings, self.trails, self.notes)):
            s, ended = self.frame_states[i, k], bool(self.frame_ended[i, k])
            u = self.frame_inputs[i, k] if (self._inputs and not ended) else (None, None)
            changed += drawing.update(s[0], s[1], s[2], *u)
            for artist in drawing.artists:
                artist.set_alpha(ENDED_ALPHA if ended else None)
            note.set_visible(ended and self.runs[i].status != "finished")
            note.set_position((s[0] + drawing.size, s[1] + 0.5 * drawing.size))
            # the trail: the path over the last `trail` time units, fading with age
            xy = self.frame_states[i, first : k + 1, :2]
            if self.trail > 0 and len(xy) > 1:
                age = t - self.times[first:k]  # the age of each segment's start
                alpha = np.ones_like(age) if math.isinf(self.trail) else np.clip(1.0 - age / self.trail, 0.0, 1.0)
                rgba = np.tile(to_rgba(drawing.color), (len(age), 1))
                rgba[:, 3] = 0.15 + 0.85 * alpha
                trail.set_segments(np.stack([xy[:-1], xy[1:]], axis=1))
                trail.set_color(rgba)
            else:
                trail.set_segments([])
            changed += [trail, note]
        self._set_title(t)
        return changed + [self._title_artist]

    def _set_title(self, t: float) -> None:
        clock = f"t = {t:.2f}{' s' if self.runs[0].units == 'si' else ''}"
        if abs(self.speed - 1.0) > 1e-9:
            clock += f"  ({self.speed:.3g}× speed)"
        self._title_artist.set_text(f"{self._title}   {clock}" if self._title else clock)

    # -- output
    def save(self, path, *, dpi: float = 80, progress: bool = False) -> Path:
        """Write the animation: .gif (pillow), .mp4 (ffmpeg, when installed) or .html (a page that plays it).

        Written under a temporary name and moved into place, so an interrupted save leaves no partial
        file under path.

        Parameters
        ----------
        path : str or Path
            The file; its suffix chooses the format.
        dpi : float
            The resolution (> 0).
        progress : bool
            Show a progress bar of the frames written.

        Returns
        -------
        Path
            The path written.

        Raises
        ------
        PvtolInputError
            For an unknown format, a dpi that is not positive or an unwritable path.
        """
        from .._validate import file_path
        from ..simulation import atomic_write

        path = file_path("path", path)
        suffix = path.suffix.lower()
        dpi = check_dpi(dpi)
        chosen = self.writer_for(suffix)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=self.n_frames, desc=f"writing {path.name}", unit="frame", leave=False)

        def write(tmp):
            callback = (lambda i, n: bar.update(1)) if bar is not None else None
            self.animation.save(tmp, writer=chosen, dpi=dpi, progress_callback=callback)

        try:
            return atomic_write(path, write)
        finally:
            if bar is not None:
                bar.close()

    def writer_for(self, suffix: str):
        """The matplotlib writer for a file suffix (see `writer`).

        Parameters
        ----------
        suffix : str
            ".gif", ".mp4" or ".html".

        Returns
        -------
        matplotlib.animation.AbstractMovieWriter
            The writer, at this animation's fps.

        Raises
        ------
        PvtolInputError
            For an unknown suffix.
        """
        return writer(suffix, self.fps)

    def to_html(self) -> str:
        """The animation as an HTML snippet with its frames embedded (matplotlib's to_jshtml)."""
        return self.animation.to_jshtml(fps=self.fps, default_mode="loop")

    def _repr_html_(self) -> str:  # a notebook shows it inline
        return self.to_html()

    def __repr__(self) -> str:
        return (
            f"<pvtol Animation: {len(self.runs)} run(s), {self.n_frames} frames at {self.fps:g} fps, "
            f"t = {self.times[0]:g} ... {self.times[-1]:g}, speed {self.speed:.3g}>"
        )


def _axes_arg(ax, layout: str, n: int):
    from matplotlib.axes import Axes

    if ax is None:
        return None
    if layout == "overlay":
        if not isinstance(ax, Axes):
            raise PvtolInputError(f"ax: layout 'overlay' draws on one matplotlib Axes, got {_show(ax)}")
        return [ax]
    many = list(ax) if isinstance(ax, (Sequence, np.ndarray)) else None
    if many is None or len(many) != n or not all(isinstance(a, Axes) for a in many):
        raise PvtolInputError(f"ax: layout 'side-by-side' draws on one Axes per trajectory ({n}); got {_show(ax)}")
    if len({id(a.figure) for a in many}) != 1:
        raise PvtolInputError("ax: the Axes of a side-by-side animation must belong to one figure")
    return many


def animate(
    results,
    *,
    labels=None,
    layout: str = "overlay",
    fps: float = 25.0,
    speed: float = 1.0,
    trail: float = 3.0,
    max_frames: int = DEFAULT_MAX_FRAMES,
    t_start: float | None = None,
    t_stop: float | None = None,
    size: float | None = None,
    inputs: bool = True,
    title: str | None = None,
    xlim=None,
    ylim=None,
    ax=None,
    figsize=None,
) -> Animation:
    """Animate one or more runs of the aircraft.

    Parameters
    ----------
    results
        a `pvtol.SimulationResult` (single, or a batch: every trajectory is a run), a
        sequence of them, or a mapping {label: result}; e.g. ``simulate(x0, 20, eps=[0, 0.3])``, or
        {name: simulate(x0, 20, controller=name) for name in controllers.available()}.
    labels
        one label per trajectory; default what tells the runs apart (ε, controller).
    layout
        ``"overlay"`` (every run on one Axes) or ``"side-by-side"`` (one Axes per run, shared limits).
    fps
        frames per second of the video, in FPS_RANGE (0.1 ... 1000).
    speed
        simulation time per second of video, in SPEED_RANGE (1e-6 ... 1e6); raised when the frames
        would exceed max_frames.
    trail
        how much of the path trails the aircraft, in simulation time (>= 0; ``math.inf``: all of it),
        fading with age.
    max_frames
        the most frames (>= 1).
    t_start, t_stop
        the stretch of simulation time shown; default from the earliest sample to the latest.
    size
        the aircraft's half-span in data units; default 5 % of the paths' extent.
    inputs
        draw the thrust vector and the rolling moment (the largest |u1| of the runs draws 2.5
        half-spans, the largest |u2| sweeps 270°).
    title
        the fixed part of the title; default the controller and ε the runs share (the time is added).
    xlim, ylim
        (low, high) of the axes; default the paths' extent with room for the aircraft.
    ax
        draw on existing Axes: one Axes (overlay) or one per run (side-by-side); default a new
        figure (created with pyplot and closed again, so that a notebook shows only the animation).
    figsize
        (width, height) in inches of a new figure; default from the paths' extent.

    Returns
    -------
    Animation
        The animation; in a notebook it shows itself, ``save`` writes it.

    Raises
    ------
    PvtolInputError
        For an argument out of its range or of the wrong type, and for paths so far out (or so
        spread) that the default limits cannot be drawn at float precision.
    """
    from .path import _limits

    rs = runs(results, labels)
    layout = choice("layout", layout, LAYOUTS)
    fps, speed = check_fps(fps), check_speed(speed)
    trail = real_float("trail", trail)  # inf: the whole path
    if trail < 0:
        raise PvtolInputError(f"{label('trail')} must be >= 0 (0: no trail, inf: the whole path), got {trail:g}")
    max_frames = whole_number("max_frames", max_frames, least=1)
    size = default_size(rs) if size is None else finite_float("size", size, positive=True)
    if not isinstance(inputs, bool):
        raise PvtolInputError(f"inputs must be True or False, got {_show(inputs)}")
    xlim, ylim = _limits("xlim", xlim), _limits("ylim", ylim)
    if figsize is not None:
        figsize = items("figsize", figsize, 2, "a pair (width, height) in inches")
        figsize = tuple(finite_float("figsize", v, positive=True) for v in figsize)
    first, last = min(float(r.result.t[0]) for r in rs), max(float(r.result.t[-1]) for r in rs)
    t_start = first if t_start is None else finite_float("t_start", t_start)
    t_stop = last if t_stop is None else finite_float("t_stop", t_stop)
    if not t_start <= t_stop:
        raise PvtolInputError(f"t_start ({t_start:g}) must not be after t_stop ({t_stop:g})")
    times, speed = frame_times(t_start, t_stop, fps, speed, max_frames)
    run_axes = _axes_arg(ax, layout, len(rs))

    pad = 2.6 * size
    x0, x1, y0, y1 = extent(rs)
    xlim = xlim or (x0 - pad, x1 + pad)
    ylim = ylim or (y0 - pad, y1 + pad)
    for name, (low, high) in (("xlim", xlim), ("ylim", ylim)):
        if not (math.isfinite(high - low) and high - low > 0):
            raise PvtolInputError(
                f"{name}: the paths span {low:g} ... {high:g}, which cannot be drawn at float precision; "
                f"give {name} as (low, high) with low < high"
            )
    if run_axes is None:
        import matplotlib.pyplot as plt

        n_axes = 1 if layout == "overlay" else len(rs)
        ncols = min(n_axes, MAX_COLUMNS)
        nrows = -(-n_axes // ncols)
        if figsize is None:
            width = 5.0 if n_axes == 1 else 3.2  # inches per Axes, with its labels
            ratio = min(max((ylim[1] - ylim[0]) / (xlim[1] - xlim[0]), 0.35), 1.6)
            legend = 0.35 if layout == "overlay" and len(rs) > 1 else 0.0
            figsize = (
                width * ncols,
                ((width - 0.7) * ratio + 0.55 + 0.25 * (layout != "overlay")) * nrows + 0.45 + legend,
            )
        fig, grid = plt.subplots(
            nrows, ncols, figsize=figsize, squeeze=False, sharex=True, sharey=True, layout="constrained"
        )
        plt.close(fig)  # pyplot-made but not kept: a notebook shows the animation only, once
        flat = list(grid.flat)
        for extra in flat[n_axes:]:
            extra.set_visible(False)
        run_axes = flat[:1] * len(rs) if layout == "overlay" else flat[:n_axes]
    else:
        run_axes = run_axes * len(rs) if layout == "overlay" else run_axes
    fig = run_axes[0].figure
    used = list(dict.fromkeys(run_axes))
    for a in used:
        a.set_xlim(*xlim)
        a.set_ylim(*ylim)
        a.set_aspect("equal", adjustable="box")
        a.grid(True, alpha=0.3)
        a.set_xlabel(axis_label("x", rs[0].units))
        for target in {r.target for r, ra in zip(rs, run_axes) if ra is a and r.target is not None}:
            a.plot(*target, "+", color="0.4", markersize=10, markeredgewidth=1.2, zorder=1)
    for a in used:
        if a.get_subplotspec() is None or a.get_subplotspec().is_first_col():
            a.set_ylabel(axis_label("y", rs[0].units))
    if layout == "side-by-side":
        for r, a in zip(rs, run_axes):
            a.set_title(r.label, fontsize="medium")
    fixed = common_title(rs) if title is None else str(title)

    title_artist = fig.suptitle("") if (layout == "side-by-side" or ax is None) else used[0].set_title("")
    anim = Animation(
        fig,
        run_axes,
        rs,
        times,
        fps=fps,
        speed=speed,
        trail=trail,
        inputs=inputs,
        title=fixed,
        title_artist=title_artist,
        size=size,
    )
    if layout == "overlay" and len(rs) > 1:
        handles, names = [d.wing for d in anim.drawings], [r.label for r in rs]
        if ax is None:
            fig.legend(
                handles, names, loc="outside lower center", ncols=min(len(rs), 4), frameon=False, fontsize="small"
            )
        else:
            used[0].legend(handles, names, loc="upper right", fontsize="small")
    return anim
