"""LatencyHistogram against numpy's percentiles of the same samples."""

import numpy as np
import pytest

from flexlink_sim.simulation.latency import LatencyHistogram


def test_percentiles_are_within_one_bin_above_the_exact_ones():
    rng = np.random.default_rng(61)
    samples = rng.lognormal(mean=np.log(400e-6), sigma=0.6, size=20_000)
    h = LatencyHistogram(bin_s=10e-6)
    for s in samples:
        h.add(s)
    assert h.count == samples.size
    assert h.max_s == samples.max()
    for p in (50, 90, 99, 99.9):
        exact = np.percentile(samples, p, method="inverted_cdf")
        assert exact <= h.percentile(p) <= exact + 10e-6, p


def test_outliers_beyond_the_limit_still_count_and_the_max_is_exact():
    h = LatencyHistogram(bin_s=1e-3, limit_s=0.01)
    for s in (0.0005, 0.0005, 0.5):
        h.add(s)
    assert h.percentile(100) == 0.5
    assert h.percentile(50) == pytest.approx(0.001)
    h.add(-1e-6)  # clock skew
    assert h.count == 4
    assert h.percentile(0) == pytest.approx(0.001)


def test_empty_and_bad_arguments():
    h = LatencyHistogram()
    assert h.percentile(50) is None
    assert h.summary_us() == {"count": 0, "p50_us": None, "p99_us": None, "max_us": None}
    with pytest.raises(ValueError, match="percentile"):
        h.percentile(101)
    with pytest.raises(ValueError, match="bin_s"):
        LatencyHistogram(bin_s=0.0)
