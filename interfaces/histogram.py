"""Histograms of fixed size: percentiles of a run of any length in bounded memory."""
from __future__ import annotations

import numpy as np


class Histogram:
    """Counts in bins of ``resolution`` up to ``maximum`` (larger values in the last bin), in
    the caller's unit.

    percentile(q) returns the upper edge of the bin holding the q-th percentile, so it is exact
    to within one bin and never below the true value.
    """

    def __init__(self, resolution: float, maximum: float) -> None:
        self.resolution = resolution
        self.counts = np.zeros(int(round(maximum / resolution)) + 1, dtype=np.int64)
        self.count = 0

    def add(self, value: float) -> None:
        index = min(max(int(value / self.resolution), 0), len(self.counts) - 1)
        self.counts[index] += 1
        self.count += 1

    def percentile(self, q: float) -> float:
        if not self.count:
            return float("nan")
        rank = max(1, int(np.ceil(q / 100.0 * self.count)))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        return (index + 1) * self.resolution


class LatencyHistogram(Histogram):
    """Latencies in ms: 10 µs bins up to 1 s."""

    def __init__(self, resolution_ms: float = 0.01, max_ms: float = 1000.0) -> None:
        super().__init__(resolution_ms, max_ms)


class StepTimeHistogram(Histogram):
    """A controller's step times in µs: 2 µs bins up to 50 ms."""

    def __init__(self) -> None:
        super().__init__(2.0, 50_000.0)
