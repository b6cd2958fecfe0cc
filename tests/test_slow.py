"""The claims at full size. Not in the default run: `python -m pytest -m slow` (a few minutes)."""

import numpy as np
import pytest

from pvtol.analysis.roa import roa_map
from pvtol.analysis.theorem import run_theorem

pytestmark = pytest.mark.slow


def test_theorem_1_holds_on_a_quarter_million_states():
    res = run_theorem(2**18, seed=1, n_check=200, progress=False)
    assert res.counterexamples.shape[0] == 0
    assert np.all(res.outcome == 0)  # every trajectory converged within the horizon


def test_the_whole_theta_strip_converges_at_eps_0_on_a_400_by_400_map():
    m = roa_map(["theta", "theta_dot"], [(-np.pi / 2, np.pi / 2), (-5, 5)], 400)
    assert m.counts()["converged"] == 400 * 400
