"""Latency statistics in constant memory and O(1) per sample, for use inside a real-time
loop (no sorting, no allocation): a histogram of fixed-width bins."""

from __future__ import annotations

import numpy as np

__all__ = ["LatencyHistogram"]


class LatencyHistogram:
    """Counts of latencies in ``bin_s``-wide bins up to ``limit_s`` (above: the last bin).

    Percentiles are the upper edge of the bin that holds them, so they are exact to one
    bin (10 µs by default) and never under-report; the maximum is kept exactly.
    """

    def __init__(self, bin_s: float = 10e-6, limit_s: float = 0.1):
        if not (bin_s > 0.0 and limit_s > bin_s):
            raise ValueError(f"need 0 < bin_s < limit_s, got {bin_s}, {limit_s}")
        self.bin_s = float(bin_s)
        self.counts = np.zeros(int(np.ceil(limit_s / bin_s)) + 1, dtype=np.int64)
        self.count = 0
        self.max_s = 0.0

    def add(self, latency_s: float) -> None:
        """One sample [s]; a negative one (clock skew) counts as 0."""
        value = max(0.0, float(latency_s))
        self.counts[min(int(value / self.bin_s), self.counts.size - 1)] += 1
        self.count += 1
        if value > self.max_s:
            self.max_s = value

    def percentile(self, p: float) -> float | None:
        """The p-th percentile [s] (upper bin edge), ``None`` before the first sample."""
        if not 0.0 <= p <= 100.0:
            raise ValueError(f"percentile must be in [0, 100], got {p}")
        if self.count == 0:
            return None
        rank = max(1, int(np.ceil(p / 100.0 * self.count)))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        if index == self.counts.size - 1:  # the overflow bin: all that is known is the max
            return self.max_s
        return min((index + 1) * self.bin_s, self.max_s)

    def summary_us(self) -> dict[str, float | int | None]:
        """p50, p99 and max in µs, and the sample count."""

        def us(v: float | None) -> float | None:
            return None if v is None else round(v * 1e6, 1)

        return {
            "count": self.count,
            "p50_us": us(self.percentile(50)),
            "p99_us": us(self.percentile(99)),
            "max_us": us(self.max_s) if self.count else None,
        }
