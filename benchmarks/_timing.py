"""Shared by the benchmark scripts: the median of repeated in-process runs."""

from __future__ import annotations

import statistics
import time


def median_seconds(function, repeats: int = 7) -> float:
    """Median wall time of ``function()`` over ``repeats`` runs, after one warm-up run
    (imports and caches are not what we measure)."""
    function()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)
