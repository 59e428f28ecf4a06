"""Wall-time helpers shared by the benchmark scripts (run them as ``python benchmarks/NAME.py``,
which puts this folder on the import path: ``from timing import best_time``)."""

import statistics
import time


def wall_times(function, repeat):
    """Wall times (s) of ``repeat`` calls of ``function``, and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return times, result


def best_time(function, repeat):
    """Smallest wall time of ``repeat`` calls, and the last result."""
    times, result = wall_times(function, repeat)
    return min(times), result


def median_time(function, repeat):
    """Median wall time of ``repeat`` calls, and the last result."""
    times, result = wall_times(function, repeat)
    return statistics.median(times), result
