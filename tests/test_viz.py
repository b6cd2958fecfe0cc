"""The figures: one notation with units on every axis, the reference lines of Figs. 2-3, the
colour-blind-safe ROA palette, the sweep's axis rule, compare plots that a diverging controller
cannot flatten, ``ax=``/``axes=`` and pyplot-managed figures, no figure left open by the CLI.

Built from small synthetic results (no simulation) so that they run in a second or two."""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

import pvtol
from pvtol import PvtolInputError
from pvtol.analysis.compare import Comparison
from pvtol.analysis.roa import ROA_OUTCOMES, RoaGrid, RoaMap
from pvtol.model import STATE_NAMES
from pvtol.simulation import SimulationResult
from pvtol.viz import _labels, plot_states, plot_states_and_inputs, plots, save_figure
from pvtol.viz.compare import BAR_METRICS, BEYOND, NO_VALUE, axis_limits, plot_comparison
from pvtol.viz.roa import OUTCOME_COLORS, plot_roa_outcomes, plot_roa_settling
from pvtol.viz.robustness import LOG_SPAN, input_scale, plot_limits_map, plot_margin, plot_sweep
from pvtol.viz.theorem import plot_lyapunov, plot_peak_growth

plt = pytest.importorskip("matplotlib.pyplot")
UNIT = re.compile(r"\S \[[^\]]+\]$")  # "... [unit]"


def result(eps=0.3, n=50):
    """A single-trajectory result with made-up, smooth data (the plots only read t, states, inputs)."""
    t = np.linspace(0.0, 5.0, n)
    states = np.stack([np.cos(t + k) * (k + 1) for k in range(6)], axis=-1)
    states[:, 2] = 1.2 * np.exp(-t) * np.cos(3 * t)  # θ within ±1.2
    inputs = np.stack([1 + 3 * np.sin(t), np.cos(2 * t)], axis=-1)
    return SimulationResult(
        t=t,
        states_all=states[None],
        inputs_all=inputs[None],
        metrics=np.zeros((1, 20)),
        counts=np.zeros((1, 3)),
        status_codes=np.zeros(1, dtype=np.int64),
        end_times=np.array([5.0]),
        plant=np.array([[eps, 1.0]]),
        single=True,
        meta={"controller": {"name": "paper"}},
    )


def roa_map(r=6):
    grid = RoaGrid(("theta", "theta_dot"), ((-1.5, 1.5), (-5.0, 5.0)), r, tuple(pvtol.PAPER_X0))
    outcome = np.arange(r * r).reshape(r, r) % len(ROA_OUTCOMES)  # every class present
    settle = np.where(outcome == 0, 10.0 + np.arange(r * r).reshape(r, r), np.nan)
    return RoaMap(
        grid, 0.3, outcome, settle, settle, settle, settings={"controller": {"name": "paper"}, "settle_tol": 1e-2}
    )


def sweep_result(peaks, param="eps"):
    v = np.linspace(0.0, 1.0, len(peaks))
    peaks = np.asarray(peaks, dtype=float)
    example = {
        "outcome": np.zeros(len(v), dtype=int),
        "settling_time": 10 + v,
        "peak_u1": peaks,
        "min_u1": -peaks,
        "peak_u2": peaks * 2,
    }
    sample = {
        "converged_fraction": 1 - v / 2,
        "settling_median": 9 + v,
        "settling_p95": 12 + v,
        "peak_u1_median": peaks / 2,
        "peak_u2_median": peaks,
    }
    edges = {
        "lower": None,
        "upper": {"value": 0.8, "reconverging": {"dense": [(0.85, 0.9)], "grid": []}},
        "dense_step": 0.01,
    }
    return SimpleNamespace(param=param, values=v, settings={"n_sample": 4}, example=example, sample=sample, edges=edges)


def margin_result():
    eps = np.linspace(-1.0, 1.0, 21)
    ev = np.array([[complex(-1 + 0.9 * e - 0.1 * k, k) for k in range(6)] for e in eps])
    return SimpleNamespace(
        grid=eps,
        eigenvalues=ev,
        eps_min=None,
        eps_max=0.8,
        controller={"name": "paper"},
        interval_text=lambda: "(-inf, 0.8000)",
    )


def comparison(table_peak_u1, conv):
    """Two cases, three controllers; peak_u1 and the converged fractions as given, the rest tame."""
    n_c, n_k = np.shape(table_peak_u1)
    tame = np.arange(1.0, 1.0 + n_c * n_k).reshape(n_c, n_k)
    table = {m: tame.copy() for m, _, _ in BAR_METRICS}
    table["peak_u1"] = np.asarray(table_peak_u1, dtype=float)
    table["converged_fraction"] = np.asarray(conv, dtype=float)
    table["roa_converged_fraction"] = np.full((n_c, n_k), 0.5)
    return Comparison(("paper", "lqr", "hauser")[:n_c], ("nominal", "eps=0.5")[:n_k], table, 16, 4)


def limits_map():
    return {
        "u1_max": np.array([1.5, 50.0]),
        "u2_max": np.array([2.0, 10.0]),
        "outcome": np.array([[2, 2], [0, 2]]),
        "u1_min": 0.0,
        "outcomes": ("converged", "diverged", "left_domain", "undecided"),
    }


#: every plot function of pvtol.viz, called on small data: name -> (function(ax or axes) -> Figure,
#: number of panels or None for ax=)
FIGURES = {
    "plot_states": (lambda axes=None: plot_states(result(), axes=axes), 6),
    "plot_states_and_inputs": (
        lambda axes=None: plot_states_and_inputs({"a": result(0), "b": result(0.3)}, axes=axes),
        8,
    ),
    "plot_roa_outcomes": (lambda ax=None: plot_roa_outcomes(roa_map(), ax=ax), None),
    "plot_roa_settling": (lambda ax=None: plot_roa_settling(roa_map(), ax=ax), None),
    "plot_margin": (lambda axes=None: plot_margin(margin_result(), axes=axes), 2),
    "plot_sweep": (lambda axes=None: plot_sweep(sweep_result([1.0, 2.0, 5.0]), axes=axes), 6),
    "plot_limits_map": (lambda ax=None: plot_limits_map(limits_map(), ax=ax), None),
    "plot_comparison": (
        lambda axes=None: plot_comparison(
            comparison([[1, 2], [1e16, np.inf], [np.nan, 3]], [[1, 1], [0.5, 0.5], [1, 1]]), axes=axes
        ),
        6,
    ),
    "plot_peak_growth": (
        lambda axes=None: plot_peak_growth(
            np.array([1.0, 1.4, 1.5, 1.55]),
            np.array([2.0, 10.0, 40.0, 300.0]),
            np.array([3.0, 50.0, 900.0, 1e5]),
            {
                "bins": [
                    {
                        "delta_lo": 0.01,
                        "delta_hi": 0.1,
                        "median_u1": 100.0,
                        "max_u1": 300.0,
                        "median_u2": 1e4,
                        "max_u2": 1e5,
                        "count": 2,
                    },
                    {
                        "delta_lo": 0.1,
                        "delta_hi": 1.0,
                        "median_u1": 5.0,
                        "max_u1": 10.0,
                        "median_u2": 20.0,
                        "max_u2": 50.0,
                        "count": 2,
                    },
                ],
                "slopes": {"u1": {"median": -1.3}, "u2": {"median": -2.7}},
                "fit_delta_max": 1.0,
                "fit_min_count": 1,
            },
            axes=axes,
        ),
        2,
    ),
    "plot_lyapunov": (
        lambda axes=None: plot_lyapunov(
            np.linspace(0, 5, 30), np.exp(-np.linspace(0, 5, 30)), -np.exp(-np.linspace(0, 5, 30)), 2.0, axes=axes
        ),
        2,
    ),
}
#: categorical axes (they name what they list and have no unit): (function, "x" or "y", label start)
CATEGORICAL = {
    ("plot_sweep", "y", "example outcome"),
    ("plot_comparison", "x", "case"),
    ("plot_limits_map", "y", "example outcome"),
}


def _axis_label(ax, which: str) -> str:
    """The label of ax's x or y axis, or of an axis it shares (shared time axes are labelled once)."""
    text = ax.get_xlabel() if which == "x" else ax.get_ylabel()
    if text:
        return text
    shared = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
    return next(
        (
            s.get_xlabel() if which == "x" else s.get_ylabel()
            for s in shared.get_siblings(ax)
            if (s.get_xlabel() if which == "x" else s.get_ylabel())
        ),
        "",
    )


# -- the notation table


def test_the_table_writes_states_inputs_eps_and_time_one_way_in_both_unit_systems():
    assert [_labels.symbol(n) for n in STATE_NAMES] == [
        r"$x$",
        r"$y$",
        r"$\theta$",
        r"$\dot{x}$",
        r"$\dot{y}$",
        r"$\dot{\theta}$",
    ]
    assert _labels.label("theta_dot") == r"$\dot{\theta}$ [rad/T]" and _labels.label("t") == r"$t$ [T]"
    assert _labels.label("eps") == r"$\varepsilon$ [1]" and _labels.equals("eps", 0.3) == r"$\varepsilon$ = 0.3"
    si = {n: _labels.unit(n, "si") for n in ("x", "theta", "x_dot", "theta_dot", "t", "u1", "u2")}
    assert si == {"x": "m", "theta": "rad", "x_dot": "m/s", "theta_dot": "rad/s", "t": "s", "u1": "N", "u2": "N m"}
    assert _labels.label("u1", "si") == r"$u_1$ [N]"
    for name, q in _labels.QUANTITIES.items():  # every quantity has a unit, or is categorical ("")
        assert q.normalized is not None, name


def test_the_table_refuses_unknown_names_unknown_systems_and_quantities_with_no_si_unit():
    with pytest.raises(PvtolInputError, match=r"unknown name 'thetadot'; valid: x, y, theta"):
        _labels.label("thetadot")
    with pytest.raises(PvtolInputError, match=r"unknown units 'imperial'; valid: normalized, si"):
        _labels.label("x", "imperial")
    with pytest.raises(PvtolInputError, match=r"'effort' .* no single unit in units='si'"):
        _labels.label("effort", "si")


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_axis_has_a_label_from_the_table_with_a_unit(name):
    fig = FIGURES[name][0]()
    units = {_labels.label(q) for q in _labels.QUANTITIES}  # the table's labels, no prefix or suffix
    seen = 0
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for which in ("x", "y"):
            if hasattr(ax, "_colorbar") and which == "x":
                continue  # a vertical colour bar has one axis
            text = _axis_label(ax, which)
            if any(n == name and w == which and text.startswith(start) for n, w, start in CATEGORICAL):
                continue
            assert UNIT.search(text), (name, which, text)
            # the symbol and unit are the table's: some table label is a part of this one
            assert any(
                u.split(" [")[0] in text and text.endswith("[" + u.split(" [")[1]) for u in units if " [" in u
            ), (name, which, text)
            seen += 1
    assert seen >= 2


def test_no_hand_written_state_or_eps_labels_are_left_in_the_figures():
    """ε and the states appear in texts only as the table writes them (no "eps", "theta", "x_dot")."""
    for name, (draw, _) in FIGURES.items():
        fig = draw()
        texts = [t.get_text() for t in fig.findobj(matplotlib.text.Text)]
        for text in texts:
            assert not re.search(
                r"\b(eps|epsilon|theta|x_dot|y_dot|theta_dot)\b",
                text.replace("\\theta", "").replace("\\varepsilon", ""),
            ), (name, text)
            assert "ε" not in text and "θ" not in text, (name, text)  # the Unicode spellings are not used


# -- Figs. 2-3


def test_figs_2_and_3_have_the_reference_lines_at_u1_0_and_theta_pm_pi_2_labelled_once():
    fig = plot_states_and_inputs(result())
    panels = {ax.get_ylabel(): ax for ax in fig.axes}
    theta, u1 = panels[_labels.label("theta")], panels[_labels.label("u1")]
    refs = {ax: [ln for ln in ax.lines if (ln.get_gid() or "").startswith("reference:")] for ax in fig.axes}
    assert sorted(ln.get_ydata()[0] for ln in refs[theta]) == [-math.pi / 2, math.pi / 2]
    assert all(ln.get_ydata()[0] == ln.get_ydata()[1] and ln.get_linestyle() == "--" for ln in refs[theta])
    assert [ln.get_ydata()[0] for ln in refs[u1]] == [0.0]
    for ax in (theta, u1):  # one legend entry per set of lines
        assert len(ax.get_legend().get_texts()) == 1
    assert [t.get_text() for t in theta.get_legend().get_texts()] == [r"$\theta = \pm\pi/2$"]
    assert [t.get_text() for t in u1.get_legend().get_texts()] == [r"$u_1 = 0$"]
    assert sum(len(v) for v in refs.values()) == 3  # no other panel has one
    lo, hi = theta.get_ylim()
    assert lo < -math.pi / 2 and hi > math.pi / 2  # the lines are in view although |θ| stays below 1.2
    fig2 = plot_states(result())
    assert sum(1 for ax in fig2.axes for ln in ax.lines if ln.get_gid() == "reference:theta") == 2


def test_fig_3_draws_each_result_with_its_data_and_a_legend_below():
    a, b = result(0.0), result(0.3)
    fig = plot_states_and_inputs([a, b])
    u2 = next(ax for ax in fig.axes if ax.get_ylabel() == _labels.label("u2"))
    data = [ln.get_ydata() for ln in u2.lines if not ln.get_gid()]
    np.testing.assert_array_equal(data[0], a.inputs[:, 1])
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [r"$\varepsilon$ = 0", r"$\varepsilon$ = 0.3"]


def test_a_runaway_result_does_not_flatten_the_others_in_figs_2_and_3():
    t = np.linspace(0.0, 10.0, 101)
    tame = result(n=101)
    tame.states_all[0] = np.exp(-t)[:, None] * np.array([2.0, 4.0, 1.0, 3.0, 1.0, 1.0])  # decays to hover
    wild = result(n=101)
    wild.states_all[0] = np.exp(t / 2)[:, None] * np.array([2.0, 4.0, 1.0, 3.0, 1.0, 1.0])  # runs away
    wild.states_all[0, 60:, 1] = np.nan  # samples after it ended
    assert not plots.diverging(tame) and plots.diverging(wild)
    tame.t[:] = wild.t[:] = t
    fig = plot_states({"tame": tame, "wild": wild})
    x = next(ax for ax in fig.axes if ax.get_ylabel() == _labels.label("x"))
    lo, hi = x.get_ylim()
    low, pad = 2 * math.exp(-10), 0.05 * (2 - 2 * math.exp(-10))
    assert (lo, hi) == pytest.approx((low - pad, 2 + pad))  # the tame one's range, 5 % margins
    theta = next(ax for ax in fig.axes if ax.get_ylabel() == _labels.label("theta"))
    assert theta.get_ylim() == pytest.approx((-math.pi / 2 - 0.05 * math.pi, math.pi / 2 + 0.05 * math.pi))
    marks = [ln for ln in x.lines if ln.get_gid() == plots.BEYOND]
    assert len(marks) == 1 and marks[0].get_ydata()[0] == pytest.approx(hi) and marks[0].get_marker() == "^"
    first_out = t[np.argmax(2 * np.exp(t / 2) > hi)]
    assert marks[0].get_xdata()[0] == first_out
    assert sum(ln.get_gid() == plots.BEYOND for ax in fig.axes for ln in ax.lines) == 6  # one per panel
    legend = [tx.get_text() for tx in fig.legends[0].get_texts()]
    assert legend == ["tame", "wild (runs away: off scale ▲▼)"]
    # no runaway, or all of them: the usual autoscaled panels
    fig = plot_states({"a": wild, "b": wild})
    assert not any(ln.get_gid() == plots.BEYOND for ax in fig.axes for ln in ax.lines)
    assert fig.axes[0].get_ylim()[1] > 100


# -- ROA maps


def test_roa_outcomes_use_the_okabe_ito_colours_distinct_in_greyscale():
    okabe_ito = {"#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#000000"}
    assert set(OUTCOME_COLORS) <= okabe_ito and len(set(OUTCOME_COLORS)) == len(ROA_OUTCOMES)
    fig = plot_roa_outcomes(roa_map())
    cmap = fig.axes[0].images[0].get_cmap()
    got = [matplotlib.colors.to_hex(cmap(k)).upper() for k in range(len(ROA_OUTCOMES))]
    assert got == [c.upper() for c in OUTCOME_COLORS]
    legend = [matplotlib.colors.to_hex(p.get_facecolor()).upper() for p in fig.legends[0].get_patches()]
    assert legend == [c.upper() for c in OUTCOME_COLORS]  # every class is present in roa_map()
    # greyscale: the classes' lightnesses (CIE L*) differ by at least 8
    rgb = np.array([matplotlib.colors.to_rgb(c) for c in OUTCOME_COLORS])
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    y = lin @ [0.2126, 0.7152, 0.0722]
    lstar = np.where(y > 0.008856, 116 * np.cbrt(y) - 16, 903.3 * y)
    assert np.min(np.diff(np.sort(lstar))) > 8


def test_roa_settling_uses_a_uniform_colormap_a_labelled_colourbar_and_hatches_the_rest():
    m = roa_map()
    fig = plot_roa_settling(m)
    ax = fig.axes[0]
    assert ax.images[0].get_cmap().name in ("viridis", "cividis")
    bar = next(a for a in fig.axes if hasattr(a, "_colorbar"))
    assert bar.get_ylabel() == r"settling time $t_s$ (‖state‖ < 0.01 for good) [T]"
    back = [p for p in ax.patches if p.get_gid() == "not-converged"]
    assert len(back) == 1 and back[0].get_hatch()
    image = ax.images[0].get_array()
    assert np.ma.count_masked(image) == int(np.sum(m.outcome != 0))


# -- sweep


@pytest.mark.parametrize(
    "peaks, scale",
    [
        ([1.0, 5.0, 50.0], "linear"),  # spans 1.7 decades
        ([1.0, 5.0, 500.0], "log"),  # 2.7 decades, all > 0
        ([0.0, 5.0, 5e6], "linear"),  # a zero: no log
        ([1.0, np.nan, np.inf, 150.0], "log"),  # non-finite values do not count
    ],
)
def test_sweep_input_panels_are_linear_or_log_by_the_rule_never_symlog(peaks, scale):
    fig = plot_sweep(sweep_result(peaks))
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    peak = by_label[_labels.label("peak_u1")]
    assert peak.get_yscale() == scale == input_scale([np.asarray(peaks), np.asarray(peaks) / 2])
    assert by_label[_labels.label("min_u1")].get_yscale() == "linear"  # negative values
    assert all(ax.get_yscale() in ("linear", "log") for ax in fig.axes)
    assert LOG_SPAN == 100.0
    edges = [ln for ax in fig.axes for ln in ax.lines if ln.get_linestyle() == "--" and ln.get_xdata()[0] == 0.8]
    assert len(edges) == 6  # the upper edge marked on every panel


# -- compare


def test_compare_limits_come_from_the_converging_pairs_beyond_values_are_marked_and_nan_shown():
    comp = comparison([[2.0, 150.0], [1e16, np.inf], [np.nan, 3.0]], [[1, 1], [0.5, 0.5], [1, 1]])
    fig = plot_comparison(comp)
    ax = next(a for a in fig.axes if a.get_ylabel() == BAR_METRICS[3][1])  # worst peak |u1|
    assert ax.get_yscale() == "log"
    # converging pairs (paper, hauser): 2 ... 150 -> the decade below 2/1.5 and two above 150
    assert ax.get_ylim() == pytest.approx((1.0, 1e4))
    assert axis_limits(comp.table["peak_u1"], "unbounded", comp.table["converged_fraction"] == 1) == ("log", 1.0, 1e4)
    beyond = [ln for ln in ax.lines if ln.get_gid() == BEYOND]
    assert len(beyond) == 2 and all(ln.get_ydata()[0] == 1e4 for ln in beyond)  # 1e16 and inf at the edge
    texts = {t.get_text() for t in ax.texts}
    assert {"1e+16", "inf", "NaN"} <= texts
    assert len([ln for ln in ax.lines if ln.get_gid() == NO_VALUE]) == 1
    heights = sorted(round(p.get_y() + p.get_height(), 6) for p in ax.patches)
    assert heights == [1.0, 2.0, 3.0, 150.0, 1e4, 1e4]  # NaN: no height; beyond: to the edge
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["paper", "lqr", "hauser"] and "beyond the axis (value written)" in legend
    assert "NaN (no value)" in legend
    frac = next(a for a in fig.axes if a.get_ylabel() == BAR_METRICS[0][1])
    assert frac.get_ylim() == pytest.approx((0.0, 1.05)) and frac.get_yscale() == "linear"


def test_compare_without_a_converging_pair_scales_to_every_finite_value():
    assert axis_limits([[3.0, np.inf], [40.0, np.nan]], "unbounded", np.zeros((2, 2), bool)) == ("log", 1.0, 1e3)
    assert axis_limits([[0.0, 5.0]], "unbounded") == ("linear", 0.0, pytest.approx(5.75))
    assert axis_limits([[np.nan]], "time") == ("linear", 0.0, 1.0)


# -- ax= / axes= and pyplot


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_without_ax_the_figure_is_pyplot_managed(name):
    fig = FIGURES[name][0]()
    assert isinstance(fig, matplotlib.figure.Figure) and fig.number in plt.get_fignums()
    plt.close(fig)
    assert fig.number not in plt.get_fignums()


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_ax_draws_into_the_given_axes_and_returns_their_figure(name):
    draw, n = FIGURES[name]
    fig, grid = plt.subplots(1, n or 1, squeeze=False)
    before = len(plt.get_fignums())
    given = list(grid.ravel())
    got = draw(given) if n else draw(given[0])
    assert got is fig and len(plt.get_fignums()) == before  # no new figure
    assert all(a.has_data() for a in given)


@pytest.mark.parametrize("name", [n for n, (_, k) in FIGURES.items() if k])
def test_wrong_axes_are_refused_naming_the_argument(name):
    draw, n = FIGURES[name]
    fig, grid = plt.subplots(1, n + 1)
    with pytest.raises(PvtolInputError, match=rf"^axes: need a sequence of {n} matplotlib Axes .*got {n + 1} item"):
        draw(list(grid))
    with pytest.raises(PvtolInputError, match=r"^axes: need a sequence .* got one Axes"):
        draw(grid[0])
    with pytest.raises(PvtolInputError, match=r"^axes: every item must be a matplotlib Axes; got str"):
        draw(["a"] * n)
    _, other = plt.subplots(1, 1)
    with pytest.raises(PvtolInputError, match=r"^axes: the Axes must all belong to one figure"):
        draw(list(grid[: n - 1]) + [other])


@pytest.mark.parametrize("name", [n for n, (_, k) in FIGURES.items() if not k])
def test_a_wrong_ax_is_refused_naming_the_argument(name):
    with pytest.raises(PvtolInputError, match=r"^ax: need a matplotlib Axes .*got list"):
        FIGURES[name][0]([])


def test_save_figure_can_close_the_figure_also_when_writing_fails(tmp_path):
    fig = plot_states(result())
    assert save_figure(fig, tmp_path / "f.png", close=True).stat().st_size > 1000
    assert fig.number not in plt.get_fignums()
    fig = plot_states(result())
    with pytest.raises(PvtolInputError, match=r"\.png"):
        save_figure(fig, tmp_path / "f.jpg", close=True)
    assert fig.number not in plt.get_fignums()


def test_the_cli_leaves_no_open_figure(tmp_path, capsys):
    from pvtol.cli.main import main

    plt.close("all")
    assert main(["margin", "--out", str(tmp_path / "m")]) == 0
    assert (tmp_path / "m" / "margin.png").stat().st_size > 1000
    assert plt.get_fignums() == []


def test_the_cli_closes_its_figures_when_saving_fails(tmp_path, capsys, monkeypatch):
    import pvtol.viz
    from pvtol.cli.main import main

    def broken(fig, path, **kw):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(pvtol.viz, "save_figure", broken)
    plt.close("all")
    keep = plt.figure()  # a figure the caller had open before stays open
    assert main(["margin", "--out", str(tmp_path / "m")]) == 2
    assert "No space left" in capsys.readouterr().err
    assert plt.get_fignums() == [keep.number]


# ---------------------------------------------------------------- SI units (res.to_si(aircraft))


@pytest.fixture(scope="module")
def fan_run():
    fan = pvtol.Aircraft.preset("ducted-fan").with_length_unit(0.5)  # L != 1 m: a missing scale shows
    x0 = fan.state_from_si([1.0, 2.0, 0.3, 0.0, 0.0, 0.0])
    res = pvtol.simulate(
        x0, fan.time_from_si(6.0), **fan.plant_kwargs(), t_eval=np.linspace(0, fan.time_from_si(6), 61)
    )
    return fan, res, res.to_si(fan)


def test_figs_of_an_si_result_are_in_si_units_and_si_values(fan_run):
    fan, res, si = fan_run
    fig = plot_states_and_inputs(si)
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    assert set(by_label) == {
        "$x$ [m]",
        "$y$ [m]",
        r"$\theta$ [rad]",
        "$u_1$ [N]",
        r"$\dot{x}$ [m/s]",
        r"$\dot{y}$ [m/s]",
        r"$\dot{\theta}$ [rad/s]",
        "$u_2$ [N m]",
    }
    assert {ax.get_xlabel() for ax in fig.axes} - {""} == {"$t$ [s]"}
    line = by_label["$x$ [m]"].lines[0]
    np.testing.assert_allclose(line.get_xdata(), si.t)
    np.testing.assert_allclose(line.get_ydata(), si.states[:, 0])
    np.testing.assert_allclose(by_label["$u_1$ [N]"].lines[0].get_ydata(), si.inputs[:, 0])
    np.testing.assert_allclose(si.states[:, 0], res.states[:, 0] * 0.5)  # metres, not length units
    normal = plot_states(res)
    assert normal.axes[0].get_ylabel() == "$x$ [L]"


def test_path_and_animation_of_an_si_result_are_in_metres_and_seconds(fan_run):
    from pvtol.viz import animate, plot_path

    fan, res, si = fan_run
    ax = plot_path(si).axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x$ [m]", "$y$ [m]")
    path = max(ax.lines, key=lambda ln: len(ln.get_xdata()))
    np.testing.assert_allclose(path.get_xdata(), si.states[:, 0])
    np.testing.assert_allclose(path.get_ydata(), si.states[:, 1])
    anim = animate(si, max_frames=5)
    assert anim.times[-1] == pytest.approx(6.0)  # seconds of the SI run
    anim.draw_frame(4)
    assert anim._title_artist.get_text().split("t = ")[1].startswith("6.00 s")
    np.testing.assert_allclose(anim.frame_states[0, -1, :2], si.states[-1, :2], rtol=1e-12)


def test_si_and_normalized_results_cannot_share_a_figure(fan_run):
    _, res, si = fan_run
    for draw in (plot_states, lambda r: pvtol.viz.plot_path(r)):
        with pytest.raises(PvtolInputError, match=r"SI results .* cannot share a figure"):
            draw([si, res])
