"""Wilson score intervals against known values and scipy; per-set summaries."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import binomtest

from opgen_jax.evaluate.metrics import summarize, wilson_interval
from opgen_jax.evaluate.rollout import RolloutResult

TOL = 1e-4


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [(0, 10, 0.0, 0.2775), (5, 10, 0.2366, 0.7634), (10, 10, 0.7225, 1.0), (1, 10, 0.0179, 0.4042)],
)
def test_known_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=TOL) and got[1] == pytest.approx(hi, abs=TOL)


@given(n=st.integers(1, 500), frac=st.floats(0.0, 1.0))
def test_matches_scipy(n, frac):
    k = int(round(frac * n))
    ref = binomtest(k, n).proportion_ci(0.95, method="wilson")
    lo, hi = wilson_interval(k, n, z=1.959963984540054)
    assert lo == pytest.approx(ref.low, abs=1e-9) and hi == pytest.approx(ref.high, abs=1e-9)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_edge_cases():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_summarize_counts():
    n = 4
    res = RolloutResult(
        success=np.array([1, 0, 1, 0], bool), closed=np.array([1, 1, 1, 0], bool),
        distance=np.array([0.001, 0.05, 0.002, 0.3]), angle_deg=np.zeros(n), steps=np.array([10, 20, 30, 40]),
        collision=np.array([0, 1, 0, 0], bool), first_collision_step=np.array([-1, 3, -1, -1]),
        out_of_view=np.array([0, 1, 0, 3]), frames=np.array([3, 5, 8, 4]), final_poses=np.zeros((n, 7)),
    )
    s = summarize(res, np.array([1, 0, 0, 0], bool))
    assert (s["n"], s["successes"], s["collisions"], s["closed"], s["physical_successes"]) == (4, 2, 1, 3, 1)
    assert s["sr"] == 0.5 and s["wci"] == list(wilson_interval(2, 4))
    assert s["dist_mean"] == pytest.approx(np.mean([0.001, 0.05, 0.002, 0.3]))
    assert s["out_of_view_frac"] == pytest.approx(4 / 20)
    assert summarize(res)["physical_successes"] is None


def test_summarize_stop_geometry_medians():
    n = 3
    res = RolloutResult(
        success=np.zeros(n, bool), closed=np.ones(n, bool), distance=np.array([0.02, 0.05, 0.09]),
        angle_deg=np.array([10.0, 40.0, 170.0]), steps=np.full(n, 5), collision=np.zeros(n, bool),
        first_collision_step=np.full(n, -1), out_of_view=np.zeros(n), frames=np.ones(n), final_poses=np.zeros((n, 7)),
        lateral=np.array([0.001, 0.004, 0.03]), axial=np.array([-0.02, -0.05, 0.0]),
        nearest=np.array([0.01, 0.05, 0.002]), nearest_angle_deg=np.array([5.0, 40.0, 90.0]),
    )
    s = summarize(res)
    assert (s["angle_median_deg"], s["lateral_median"], s["nearest_median"], s["nearest_angle_median_deg"]) == (
        40.0, 0.004, 0.01, 40.0)
    with_at = RolloutResult(**{**res.__dict__, "angle_at": {0.05: np.array([np.nan, 20.0, 40.0]), 0.03: np.full(3, np.nan)}})
    assert summarize(with_at)["angle_at_median_deg"] == {"5cm": 30.0, "3cm": None}
    old = RolloutResult(**{**res.__dict__, "lateral": None, "axial": None, "nearest": None, "nearest_angle_deg": None})
    assert "nearest_median" not in summarize(old) and summarize(old)["angle_median_deg"] == 40.0
