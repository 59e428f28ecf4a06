"""Run independent tasks serially, on a local Dask cluster, or on an existing one.

One function, :func:`map_tasks`, serves every batch in the project (sweeps of simulated piles,
batches of photos): the caller writes the work for one item as a plain function and gets the
results back as they finish, with a one-line error in place of a result for each task that
failed. Where the tasks run is chosen by two parameters and nothing else changes:

- ``jobs=1`` and no scheduler: in this process, one after the other (Dask is not imported);
- ``jobs=N > 1``: a local Dask cluster of N worker processes, one thread each, started for the
  batch and closed after it;
- ``scheduler="tcp://host:8786"`` (or the ``DASK_SCHEDULER_ADDRESS`` environment variable): an
  existing Dask cluster; ``jobs`` is then ignored. Files the tasks read or write must be on a
  file system that the workers share with the caller.

A task's work may also be named rather than passed (:func:`resolve_function`), so that a batch
can call code of a package it does not import.
"""

import importlib
import logging
import os
import warnings

from rodsim.errors import InputError

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
CONNECT_TIMEOUT = "10s"  # how long to try reaching a given scheduler before giving up


def scheduler_address(scheduler=None):
    """Return the Dask scheduler to use: ``scheduler`` if given, else ``$DASK_SCHEDULER_ADDRESS``.

    Returns
    -------
    str or None
        The address, or None for none (an empty variable counts as none).
    """
    return scheduler or os.environ.get(SCHEDULER_ENV) or None


def resolve_function(name, option):
    """The function that ``"module:function"`` names, imported with :mod:`importlib`.

    Parameters
    ----------
    name : str
        For example ``"rodvision.measures:measure_simulated"`` (``function`` may be dotted:
        an attribute of an attribute).
    option : str
        What to name in an error message (the command-line option).

    Raises
    ------
    InputError
        ``name`` is not of that form, its module cannot be imported or it has no such callable.
    """
    module_name, _, attribute = str(name).partition(":")
    if not module_name or not attribute:
        raise InputError(f"{option}: expected MODULE:FUNCTION, got {name!r}")
    try:
        found = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(f"{option} {name}: cannot import {module_name} ({_one_line(exc)})") from None
    for part in attribute.split("."):
        found = getattr(found, part, None)
    if not callable(found):
        raise InputError(f"{option} {name}: {module_name} has no function {attribute}")
    return found


def map_tasks(func, items, *, jobs=1, scheduler=None, desc="", progress=True):
    """Call ``func(item)`` for every item and yield each outcome as its task finishes.

    Parameters
    ----------
    func : callable
        The work for one item. On a Dask cluster it runs in another process, so ``func`` must be
        picklable (a module-level function or a :func:`functools.partial` of one, not a lambda
        or a nested function) and so must every item and every result.
    items : iterable
        The task inputs; consumed at once.
    jobs : int
        Number of worker processes. 1 runs the tasks serially in this process; more starts a
        local Dask cluster with that many single-threaded worker processes.
    scheduler : str, optional
        Address of an existing Dask scheduler, e.g. ``"tcp://host:8786"``. Defaults to the
        ``DASK_SCHEDULER_ADDRESS`` environment variable; when either is set the tasks go there
        and ``jobs`` is ignored.
    desc : str
        Label of the progress bar.
    progress : bool
        Show a tqdm progress bar of tasks done (on stderr).

    Yields
    ------
    item : object
        The input of the finished task.
    result : object or None
        ``func(item)``, or None if the task failed.
    error : str or None
        None on success, else a one-line description of the failure (exception type and
        message). A failing task never stops the others.

    Raises
    ------
    InputError
        ``jobs`` is not a positive integer, or the scheduler cannot be reached.

    Notes
    -----
    Outcomes come in order of completion, which on a cluster is not the order of ``items``;
    use the yielded item to tell them apart.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"--jobs: must be a positive integer, got {jobs!r}")
    items = list(items)
    address = scheduler_address(scheduler)
    from tqdm import tqdm

    with tqdm(total=len(items), desc=desc or "tasks", unit="task", disable=not progress) as bar:
        if address is None and jobs == 1:
            outcomes = ((item, *_call(func, item)) for item in items)
        else:
            outcomes = _dask_outcomes(func, items, jobs, address)
        for outcome in outcomes:
            bar.update(1)
            yield outcome


def _call(func, item):
    """Run one task and return ``(result, None)`` or ``(None, error_line)``."""
    try:
        return func(item), None
    except Exception as exc:  # one failing task must not stop the batch
        return None, _one_line(exc)


def failure_reason(label, error):
    """The one-line reason of a failed task, naming the item: ``"LABEL: what went wrong"``.

    Parameters
    ----------
    label : str or Path
        What the task worked on (a photo, a pile's folder).
    error : str
        The error line of :func:`map_tasks`. An :class:`InputError` is given by its message
        alone, which names its file or parameter; the label is not repeated when it already
        starts the message.
    """
    prefix = f"{InputError.__name__}: "
    message = error.removeprefix(prefix)
    return message if message.startswith(f"{label}: ") else f"{label}: {message}"


def _one_line(exc):
    """Describe an exception in one line: its type and the first line of its message."""
    message = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {message[0]}" if message else type(exc).__name__


def _local_cluster(jobs):
    """Start a quiet local cluster of ``jobs`` single-threaded worker processes, no dashboard."""
    from distributed import LocalCluster

    with warnings.catch_warnings():
        # Without a dashboard the scheduler still serves health checks over HTTP and warns when
        # another cluster holds the default port 8787; it then picks a free port, which is fine.
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        return LocalCluster(
            n_workers=jobs,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )


def _dask_outcomes(func, items, jobs, address):
    """Yield ``(item, result, error)`` from a Dask cluster, in order of completion."""
    from distributed import Client, as_completed

    cluster = None if address is not None else _local_cluster(jobs)
    try:
        try:
            client = Client(cluster if cluster is not None else address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"scheduler {address}: cannot connect ({_one_line(exc)})") from None
        with client:
            futures = {client.submit(_call, func, item, pure=False): index for index, item in enumerate(items)}
            try:
                for future in as_completed(futures):
                    item = items[futures[future]]
                    try:
                        result, error = future.result()
                    except Exception as exc:  # the worker itself died or the result did not unpickle
                        result, error = None, _one_line(exc)
                    future.release()
                    yield item, result, error
            finally:
                client.cancel(list(futures))
    finally:
        if cluster is not None:
            cluster.close()
