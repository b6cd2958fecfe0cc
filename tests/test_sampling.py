"""pvtol.analysis.sampling: one box type, one Sobol sample; the states each analysis draws are the
ones it always drew (the arithmetic written out here), and the modules split out of theorem.py and
sweep.py keep their old import paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pvtol
from pvtol.analysis import _sobol, compare, edges, ltv, lyapunov, sampling, statistics, sweep, theorem


def _scaled(n, pairs, seed, clip_theta):
    """The scaling of every analysis's sample, written out: low + u (high - low), theta clipped or not."""
    lo, hi = np.array(pairs, dtype=float).T
    X = lo + _sobol.scrambled_sobol(6, seed, 0, n) * (hi - lo)
    if clip_theta:
        X[:, 2] = np.clip(X[:, 2], lo[2], hi[2])
    return X


@pytest.mark.parametrize("seed", [0, 5])
def test_each_analysis_draws_the_states_of_its_formula(seed):
    theorem_pairs = [theorem.DEFAULT_BOX[k] for k in pvtol.STATE_NAMES]
    np.testing.assert_array_equal(theorem.sobol_states(300, seed=seed), _scaled(300, theorem_pairs, seed, True))
    np.testing.assert_array_equal(sweep.sobol_states(77, seed=seed), _scaled(77, sweep.DEFAULT_BOX, seed, False))
    np.testing.assert_array_equal(compare.sample_states(9, seed), _scaled(16, sampling.BENCHMARK_BOX, seed, False))
    # the one function gives both, and a box in any of its forms gives the same numbers
    box = sampling.Box.from_dict(theorem.DEFAULT_BOX)
    for form in (box, theorem.DEFAULT_BOX, box.pairs()):
        np.testing.assert_array_equal(sampling.sobol_states(300, form, seed), theorem.sobol_states(300, seed=seed))
    np.testing.assert_array_equal(sampling.sobol_states(77, sweep.DEFAULT_BOX, seed), sweep.sobol_states(77, seed=seed))
    # a block of rows is the same rows of the whole sample
    np.testing.assert_array_equal(sampling.sobol_block(100, 50, box, seed), theorem.sobol_states(150, seed=seed)[100:])


@pytest.mark.parametrize(
    "theta",
    [
        (-math.pi / 3, math.pi / 3),
        (1.5 - 4 * math.ulp(1.5), 1.5),
        (-1.5707963, 1.5707963),
        (-1e-300, 1e-300),
        (0.25, 0.25),
        (-1.0, 1.0 + math.ulp(1.0)),
    ],
)
def test_clipping_theta_changes_no_point(theta):
    """The theorem's sample clips theta into the box, the sweep's and the comparison's do not: the
    same numbers, for wide, narrow, fixed and tiny ranges, at the start and the end of the sequence."""
    pairs = [(-5.0, 5.0), (-5.0, 5.0), theta, (-3.0, 3.0), (-3.0, 3.0), (-1.0, 1.0)]
    lo, hi = np.array(pairs).T
    for start in (0, 2**30 - 4096):
        u = _sobol.scrambled_sobol(6, 3, start, 4096)
        plain = lo + u * (hi - lo)
        np.testing.assert_array_equal(sampling.sobol_block(start, 4096, pairs, 3), plain)
        assert np.all((plain >= lo) & (plain <= hi))


def test_one_box_type_validated_in_every_form():
    box = sampling.as_box({"x": (0, 1)})
    assert box.as_dict()["x"] == (0.0, 1.0) and box.as_dict()["y"] == theorem.DEFAULT_BOX["y"]
    assert sampling.as_box(box) is box and sampling.as_box(box.pairs()) == box
    assert sampling.parse_box("x=0:1") == box and box.text().startswith("x=0:1,y=-10:10")
    lo, hi = box.bounds()
    assert lo.shape == hi.shape == (6,) and np.all(lo < hi)
    assert sampling.Box.from_pairs(sweep.DEFAULT_BOX).pairs()[2] == (-math.pi / 3, math.pi / 3)
    fixed = sampling.as_box([(1, 1)] * 6)  # a state held fixed: allowed by the box, refused by the theorem
    with pytest.raises(pvtol.PvtolInputError, match=r"x range 1.0:1.0 is empty"):
        sampling.check_box(fixed)
    with pytest.raises(pvtol.PvtolInputError, match="strictly inside"):
        sampling.check_box({"theta": (-1.0, 2.0)})
    for bad, match in [
        ([(1, 0)] * 6, "lo <= hi"),
        ([(0, 1)] * 5, "6 \\(lo, hi\\) pairs"),
        ("x=0:1", "a dict"),
        ({"q": (0, 1)}, "unknown state"),
        ({"x": (0, math.inf)}, "finite"),
    ]:
        with pytest.raises(pvtol.PvtolInputError, match=match):
            sampling.as_box(bad)
    with pytest.raises(pvtol.PvtolInputError, match="lo <= hi"):
        sampling.Box((0.0,) * 6, (-1.0,) * 6)
    with pytest.raises(pvtol.PvtolInputError, match="n must be at most"):
        sampling.sobol_states(2**30 + 1, box)


def test_the_moved_names_are_importable_where_they_were():
    for name in ("ltv_check", "ltv_reference", "check_subsample", "CHECK_TIMES", "CHECK_TOL"):
        assert getattr(theorem, name) is getattr(ltv, name)
    for name in (
        "percentiles",
        "peak_growth",
        "peak_growth_streamed",
        "delta_bins",
        "summary_statistics",
        "PERCENTILES",
        "FIT_DELTA_MAX",
        "FIT_MIN_COUNT",
    ):
        assert getattr(theorem, name) is getattr(statistics, name)
    for name in (
        "edge_side",
        "refine_edge",
        "side_text",
        "dense_step_for",
        "example_outcome",
        "example_outcomes",
        "example_edge",
        "largest_hold",
        "EDGE_METHOD",
        "BATCHED",
        "DENSE_BATCH",
    ):
        assert getattr(sweep, name) is getattr(edges, name)
    with pytest.raises(AttributeError):
        sweep.no_such_name  # noqa: B018
    assert theorem.THETA_MARGIN == sampling.THETA_MARGIN and theorem.DEFAULT_BOX == sampling.THEOREM_BOX
    assert lyapunov.sobol_states is theorem.sobol_states
    # the LTV check's own defaults are a default theorem run's
    assert all(ltv.SIMULATION[k] == theorem.DEFAULTS[k] for k in ltv.SIMULATION)


@pytest.mark.parametrize(
    "box", [[("x", (0, 1))], [[0, 1], [0, 1, 2]], 3, np.float64(1.0), "x=0:1", None.__class__, {"x": "0:1"}]
)
def test_a_malformed_box_is_the_package_error_naming_the_argument(box):
    """Ragged pairs, a number, a string or a class: refused as the box, never numpy's own error."""
    with pytest.raises(pvtol.PvtolInputError, match="box"):
        sampling.check_box(box)
