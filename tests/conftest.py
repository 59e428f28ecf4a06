"""Fixtures shared by several test modules."""

import logging

import pytest


@pytest.fixture(scope="module")
def cluster():
    """A local Dask cluster of two single-threaded worker processes (skipped without distributed)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    ) as local_cluster:
        yield local_cluster
