"""A latency histogram of fixed size: percentiles of a run of any length in bounded memory."""
from __future__ import annotations

import numpy as np


class LatencyHistogram:
    """Counts in bins of ``resolution_ms`` up to ``max_ms`` (larger values in the last bin).

    percentile(q) returns the upper edge of the bin holding the q-th percentile, so it is exact
    to within one bin (10 µs by default) and never below the true value.
    """

    def __init__(self, resolution_ms: float = 0.01, max_ms: float = 1000.0) -> None:
        self.resolution_ms = resolution_ms
        self.counts = np.zeros(int(round(max_ms / resolution_ms)) + 1, dtype=np.int64)
        self.count = 0

    def add(self, latency_ms: float) -> None:
        index = min(max(int(latency_ms / self.resolution_ms), 0), len(self.counts) - 1)
        self.counts[index] += 1
        self.count += 1

    def percentile(self, q: float) -> float:
        if not self.count:
            return float("nan")
        rank = max(1, int(np.ceil(q / 100.0 * self.count)))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        return (index + 1) * self.resolution_ms
