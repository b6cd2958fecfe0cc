"""Figures of the paper's claims at scale: peak growth near θ0 = ±π/2 (Theorem 1) and the
Lyapunov function of section 4 along a trajectory.

Each draws on ``axes`` (default: a new pyplot figure) and returns the Figure; matplotlib is
imported inside each function, labels come from `pvtol.viz._labels`.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import PvtolInputError
from . import _figure
from ._labels import equals, label


def plot_peak_growth(
    theta0, peak_u1, peak_u2, growth: dict, *, max_points: int = 20_000, seed: int = 0, figsize=(10.0, 4.5), axes=None
):
    """Log-log: peak |u1| and peak |u2| against δ = π/2 − |θ0|, one panel each.

    Points: at most ``max_points`` trajectories (a seeded random subset); lines: the bin medians
    and maxima of ``growth`` (`pvtol.analysis.theorem.peak_growth`) and the fitted line
    through the near-edge bin medians, with its slope in the legend. ``axes``: two Axes (peak
    |u1|, peak |u2|). Returns the Figure.
    """
    theta0 = np.asarray(theta0, dtype=float)
    if theta0.ndim != 1 or theta0.size == 0:
        raise PvtolInputError("theta0 must be a non-empty 1-D array")
    # only the drawn subset is read (theta0 and the peaks may be memory maps of a run larger than memory)
    pick = np.arange(theta0.size)
    if theta0.size > max_points:
        pick = np.sort(np.random.default_rng(seed).choice(theta0.size, max_points, replace=False))
    delta = math.pi / 2 - np.abs(theta0[pick])
    rows = growth["bins"]
    centre = np.array([math.sqrt(r["delta_lo"] * r["delta_hi"]) for r in rows])
    fig, cells, owned = _figure.panel_axes(axes, 2, nrows=1, ncols=2, figsize=figsize, what="peak |u1|, peak |u2|")
    for ax, name, peak in ((cells[0], "u1", peak_u1), (cells[1], "u2", peak_u2)):
        peak = np.asarray(peak, dtype=float)
        ok = np.isfinite(peak[pick]) & (peak[pick] > 0)
        ax.loglog(
            delta[ok],
            peak[pick][ok],
            ".",
            markersize=1.5,
            alpha=0.3,
            color="0.5",
            label=f"trajectories ({ok.sum():,})",
            rasterized=True,
        )
        med = np.array([r[f"median_{name}"] for r in rows])
        mx = np.array([r[f"max_{name}"] for r in rows])
        ax.loglog(centre, med, "o-", color="C0", label="bin median")
        ax.loglog(centre, mx, "s--", color="C3", label="bin max")
        slope = growth["slopes"][name]["median"]
        use = np.array(
            [
                r["delta_hi"] <= growth["fit_delta_max"] * (1 + 1e-12) and r["count"] >= growth["fit_min_count"]
                for r in rows
            ]
        )
        if np.isfinite(slope) and use.sum() >= 2:
            xs = centre[use]
            coef = np.polyfit(np.log10(xs), np.log10(med[use]), 1)
            ax.loglog(
                xs,
                10 ** np.polyval(coef, np.log10(xs)),
                "-",
                color="k",
                linewidth=2,
                label=f"fit to medians: slope {slope:.2f}",
            )
        ax.set_xlabel(label("delta"))
        ax.set_ylabel(label(f"peak_{name}"))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    _figure.title(
        fig,
        cells[0],
        f"Theorem 1 sample, {equals('eps', 0)}: peak inputs as "
        r"$\theta_0 \to \pm\pi/2$",
        owned,
    )
    return fig


def plot_lyapunov(t, V, Vdot, T: float, *, title: str | None = None, figsize=(8.0, 6.0), axes=None):
    """V(t) (log scale) and V̇(t) of section 4 along one trajectory, with T (after which
    |r2| < 1/10 for good) marked. ``axes``: two Axes (V, V̇). Returns the Figure."""
    t = np.asarray(t, dtype=float)
    V = np.asarray(V, dtype=float)
    Vdot = np.asarray(Vdot, dtype=float)
    if not (t.shape == V.shape == Vdot.shape) or t.ndim != 1:
        raise PvtolInputError(f"t, V, Vdot must be 1-D arrays of one length; got {t.shape}, {V.shape}, {Vdot.shape}")
    fig, (ax1, ax2), owned = _figure.panel_axes(
        axes, 2, nrows=2, ncols=1, figsize=figsize, what="V, V_dot", sharex=True
    )
    ax1.semilogy(t, np.where(V > 0, V, np.nan), color="C0")
    ax1.set_ylabel(label("V"))
    ax2.plot(t, Vdot, color="C1")
    ax2.axhline(0.0, color="k", linewidth=0.8)
    ax2.set_yscale("symlog", linthresh=1e-3)
    ax2.set_ylabel(label("V_dot"))
    ax2.set_xlabel(label("t"))
    if not owned:
        ax1.set_xlabel(label("t"))
    for ax in (ax1, ax2):
        if np.isfinite(T):
            ax.axvline(T, color="C3", linestyle="--", label=f"$T$ = {T:.3f} ($|r_2| < 1/10$ after)")
        ax.grid(True, which="both", alpha=0.3)
    if np.isfinite(T):
        ax1.legend(fontsize=8)
    _figure.title(fig, ax1, title or "Section 4: the Lyapunov function along the paper's example", owned)
    return fig


__all__ = ["plot_peak_growth", "plot_lyapunov"]
