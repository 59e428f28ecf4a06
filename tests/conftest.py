"""Fixtures shared by several test modules."""

import pytest


@pytest.fixture(scope="module")
def cluster():
    """A local Dask cluster of two single-threaded worker processes (skipped without distributed)."""
    pytest.importorskip("distributed")
    from rodsim.tasks import _local_cluster

    with _local_cluster(2) as local_cluster:
        yield local_cluster


@pytest.fixture(autouse=True)
def no_scheduler_from_environment(monkeypatch):
    """No test sends its tasks to a Dask scheduler named by the environment of whoever runs it."""
    from rodsim.tasks import SCHEDULER_ENV

    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
