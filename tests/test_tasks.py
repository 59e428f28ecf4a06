"""rodsim.tasks.map_tasks: the same outcomes serially, on a local cluster and on a given scheduler."""

import math
import os

import pytest

from rodsim.errors import InputError
import rodsim.tasks
from rodsim.tasks import SCHEDULER_ENV, map_tasks, scheduler_address


def root_or_fail(x):
    """A picklable task: the square root, failing with ValueError for negative numbers."""
    if x < 0:
        raise ValueError(f"negative input {x}\nsecond line that must not show")
    return math.sqrt(x), os.getpid()


ITEMS = [4.0, -1.0, 9.0, 16.0, -2.0, 25.0]


def outcomes_by_item(**kwargs):
    """Run ITEMS through map_tasks and return {item: (root, error)} and the set of worker pids."""
    outcomes = {}
    pids = set()
    for item, result, error in map_tasks(root_or_fail, ITEMS, progress=False, **kwargs):
        outcomes[item] = (None if result is None else result[0], error)
        if result is not None:
            pids.add(result[1])
    return outcomes, pids


def check_outcomes(outcomes):
    assert set(outcomes) == set(ITEMS)
    for item, (root, error) in outcomes.items():
        if item < 0:
            assert root is None
            assert error == f"ValueError: negative input {item}"
        else:
            assert error is None
            assert root == pytest.approx(math.sqrt(item))


def test_serial_runs_in_process_and_reports_failures(monkeypatch):
    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
    outcomes, pids = outcomes_by_item()
    check_outcomes(outcomes)
    assert pids == {os.getpid()}


def test_serial_yields_in_item_order(monkeypatch):
    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
    assert [item for item, _, _ in map_tasks(root_or_fail, ITEMS, progress=False)] == ITEMS


def test_given_scheduler_gives_same_outcomes_in_other_processes(cluster):
    outcomes, pids = outcomes_by_item(scheduler=cluster.scheduler_address)
    check_outcomes(outcomes)
    assert os.getpid() not in pids


def test_environment_variable_selects_the_scheduler(cluster, monkeypatch):
    monkeypatch.setenv(SCHEDULER_ENV, cluster.scheduler_address)
    assert scheduler_address() == cluster.scheduler_address
    outcomes, pids = outcomes_by_item()
    check_outcomes(outcomes)
    assert os.getpid() not in pids


def test_explicit_scheduler_wins_over_environment(monkeypatch):
    monkeypatch.setenv(SCHEDULER_ENV, "tcp://from-env:8786")
    assert scheduler_address("tcp://given:8786") == "tcp://given:8786"
    monkeypatch.setenv(SCHEDULER_ENV, "")
    assert scheduler_address() is None


def test_jobs_two_starts_a_local_cluster_of_two_workers(monkeypatch):
    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
    outcomes, pids = outcomes_by_item(jobs=2)
    check_outcomes(outcomes)
    assert os.getpid() not in pids
    assert 1 <= len(pids) <= 2


@pytest.mark.parametrize("jobs", [0, -3, 1.5, "2", True])
def test_nonsense_jobs_is_an_input_error(jobs):
    with pytest.raises(InputError, match="--jobs"):
        list(map_tasks(root_or_fail, ITEMS, jobs=jobs, progress=False))


def test_unreachable_scheduler_is_an_input_error(monkeypatch):
    monkeypatch.setattr(rodsim.tasks, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(InputError, match="scheduler tcp://127.0.0.1:1: cannot connect"):
        list(map_tasks(root_or_fail, ITEMS, scheduler="tcp://127.0.0.1:1", progress=False))
