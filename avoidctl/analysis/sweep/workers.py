"""Where the chunks of a sweep or a fit run: here, on this machine's cores, or on a Dask
cluster.

Each way runs one function over the same items and hands the results back in the items'
order, whatever order they finish in, so that the rows come out as one worker writes
them. What every item needs (the logs, the grid, the trials) is ``shared``: shipped once
to each worker, not with each item (a pool's initializer; on a cluster, a task of its own
that every item's task depends on, fetched once by each worker that runs one). Each
worker tells of its work as it goes (``report``), for the one progress bar.

The pool's processes come from a fork server (spawn where there is none): a fork of this
process would copy a progress bar's thread mid-stride. On a cluster, a task whose worker
is lost is run again by Dask's scheduler; its result is taken from its one future, so no
row is given twice or left out (its progress may then count some work twice). The shared
data is a task, not scattered data, for the same reason: the scheduler's memory manager
keeps one copy of data no task is waiting for, and a scattered copy lost with its worker
cannot be made again (every task that needs it is cancelled), where a task is run again.
"""

from __future__ import annotations

import os
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from avoidctl.errors import InputError, require_extra

S = TypeVar("S")
I = TypeVar("I")  # noqa: E741
R = TypeVar("R")
S_contra = TypeVar("S_contra", contravariant=True)
I_contra = TypeVar("I_contra", contravariant=True)
R_co = TypeVar("R_co", covariant=True)

Report = Callable[[int], None]

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
POOL_START_S = 1.0  # about what a pool takes to start and be given its data (measured: 0.9 s)
AHEAD = 2  # items in flight per worker: the next is ready when one ends, and few wait done


class Task(Protocol[S_contra, I_contra, R_co]):
    """A unit of work: a module-level function (a worker imports it by name)."""

    def __call__(self, shared: S_contra, item: I_contra, report: Report, /) -> R_co: ...


def available_cores() -> int:
    """The cores this process may run on (its affinity, as a batch job's allotment is)."""
    if hasattr(os, "process_cpu_count"):  # Python 3.13
        return int(os.process_cpu_count() or 1)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class Workers:
    """Where tasks run: here, one at a time (``count`` 1), or ``count`` at once elsewhere
    (the subclasses' ``_spread``). ``chosen``: the count is the user's, so work is spread
    however little (else only when that saves more than POOL_START_S). ``same_files``:
    the workers read the files this process reads (else a log's readings are shipped to
    them)."""

    count = 1
    chosen = True
    same_files = True
    fewer = "use fewer --workers"  # how the user has fewer of them (a budget's message)

    def map(
        self,
        task: Task[S, I, R],
        shared: S,
        items: Sequence[I],
        report: Report | None,
        seconds: float,
        warm_up_s: float = 0.0,
    ) -> Iterator[R]:
        """``task(shared, item, report)`` for each item, the results in the items' order;
        ``seconds``: about how long the items take on one core (``warm_up_s`` more for a
        worker's first: what it imports)."""
        told = report or _ignore
        if not self.spreads(seconds, len(items), warm_up_s):
            return (task(shared, item, told) for item in items)
        return self._spread(task, shared, items, told)

    def spreads(self, seconds: float, items: int, warm_up_s: float = 0.0) -> bool:
        """Whether ``items`` items taking about ``seconds`` on one core are spread: when
        the count was chosen, or when that saves more than a pool's start and warm-up."""
        if self.count == 1 or items < 2:
            return False
        saved = seconds * (1 - 1 / min(self.count, items))
        return self.chosen or saved >= POOL_START_S + warm_up_s

    def _spread(
        self, task: Task[S, I, R], shared: S, items: Sequence[I], told: Report
    ) -> Iterator[R]:
        raise NotImplementedError

    def within(self, most: int) -> Workers:
        """As many as ``most`` when the count is the default (the user's is kept)."""
        return self


class Pool(Workers):
    """This machine's cores: a concurrent.futures process pool, one for each map, its
    processes forked from a fork server that has imported the modules of the tasks
    (``tasks``) already."""

    def __init__(self, count: int, chosen: bool, tasks: Sequence[str]) -> None:
        self.count = count
        self.chosen = chosen  # the commands start its server early (``start_early``)
        self.tasks = tasks

    def within(self, most: int) -> Workers:
        if self.chosen or most >= self.count:
            return self
        return Pool(most, False, self.tasks) if most > 1 else Workers()

    def _spread(
        self, task: Task[S, I, R], shared: S, items: Sequence[I], told: Report
    ) -> Iterator[R]:
        import threading
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        context = _context(self.tasks)
        queue = context.SimpleQueue()  # put whole before a task returns: never after its result
        drain = threading.Thread(target=_drain, args=(queue, told), daemon=True)
        drain.start()
        size = min(self.count, len(items))
        pool = ProcessPoolExecutor(size, context, initializer=_install, initargs=(shared, queue))
        try:
            yield from _in_order(lambda item: pool.submit(_run, task, item), items, AHEAD * size)
        except BrokenProcessPool:
            raise InputError(
                "a worker process ended before its work was done (killed, or out of "
                "memory?): lower --memory-budget or --workers"
            ) from None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            queue.put(None)
            drain.join()
            queue.close()


def _context(tasks: Sequence[str]) -> Any:
    import multiprocessing

    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(method)
    if method == "forkserver":
        # the tasks' modules, imported once in the server: each worker then starts at once
        context.set_forkserver_preload(list(tasks))
    return context


def _start_server(tasks: Sequence[str]) -> None:
    """Start the fork server now, not at the first task: it imports the tasks' modules
    (a sweep's in 0.3 s, a fit's with scipy.optimize in over a second) on another core
    while this process reads the profile and the logs and builds the grid."""
    context = _context(tasks)
    if context.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


_shared: Any = None
_told: Any = None


def _install(shared: object, told: Any) -> None:
    """A pool process's start: the shared data, once; Ctrl-C is for the parent, which
    stops the pool (a worker's KeyboardInterrupt would only print a traceback)."""
    import signal

    global _shared, _told
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _shared, _told = shared, told


def _run(task: Task[Any, I, R], item: I) -> R:
    return task(_shared, item, _told.put)


def _drain(told: Any, report: Report) -> None:
    while (n := told.get()) is not None:
        report(n)


def _ignore(n: int) -> None:
    pass


class _Result(Protocol[R_co]):
    def result(self) -> R_co: ...


def _in_order(submit: Callable[[I], _Result[R]], items: Iterable[I], ahead: int) -> Iterator[R]:
    """Each item's result in the items' order, at most ``ahead`` submitted and not yet
    given back (so that finished results do not pile up behind a slow one)."""
    pending: deque[_Result[R]] = deque()
    for item in items:
        pending.append(submit(item))
        if len(pending) >= ahead:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


class Cluster(Workers):
    """A Dask cluster through its scheduler: as many tasks at once as its workers have
    threads. The workers may be other machines: logs are shipped, not read there."""

    same_files = False
    chosen = True
    fewer = "run the cluster's workers with fewer threads (dask worker --nthreads)"

    def __init__(self, client: Any, address: str) -> None:
        self.client, self.address = client, address
        self.threads = sum(client.nthreads().values())  # 0: no workers yet
        self.count = max(self.threads, 1)

    def spreads(self, seconds: float, items: int, warm_up_s: float = 0.0) -> bool:
        """Always, however small the work or few the workers: the user asked for the
        cluster (its workers may still be starting: a batch system's jobs in a queue)."""
        return items > 0

    def _spread(
        self, task: Task[S, I, R], shared: S, items: Sequence[I], told: Report
    ) -> Iterator[R]:
        import dask
        from distributed import KilledWorker
        from distributed.client import FutureCancelledError

        from avoidctl.analysis.sweep.scheduler import one_line

        topic = f"avoidctl-progress-{uuid.uuid4().hex}"
        self.client.subscribe_topic(topic, lambda event: told(event[1]))
        with dask.config.set({"distributed.admin.large-graph-warning-threshold": "1TB"}):
            # the logs go to the scheduler once, as this one task: not a graph too large
            on_workers = self.client.submit(
                _given, shared, key=f"avoidctl-shared-{uuid.uuid4().hex}", pure=False
            )
        pending: list[Any] = []

        def submit(item: I) -> Any:
            future = self.client.submit(_on_worker, task, on_workers, item, topic, pure=False)
            pending.append(future)
            return future

        try:
            yield from _in_order(submit, items, AHEAD * self.count)
        except KilledWorker as exc:
            raise InputError(
                f"the cluster's workers died running one task ({one_line(exc)}): see their "
                "logs (out of memory? lower --memory-budget)"
            ) from None
        except FutureCancelledError as exc:
            if "scheduler-connection-lost" in str(exc):
                raise InputError(
                    f"lost the connection to the cluster's scheduler at {self.address} "
                    "mid-run (stopped, or its machine unreachable)"
                ) from None
            raise InputError(
                f"the cluster dropped a task before it was done ({one_line(exc)}): was its "
                "scheduler restarted, or the task cancelled by another client?"
            ) from None
        finally:
            self.client.cancel([f for f in pending if not f.done()])
            self.client.cancel([on_workers])
            self.client.unsubscribe_topic(topic)


def _given(shared: S) -> S:
    """The shared data as a task's result: what Dask can run again if it is lost."""
    return shared


def _on_worker(task: Task[S, I, R], shared: S, item: I, topic: str) -> R:
    from distributed import get_worker

    worker = get_worker()
    return task(shared, item, lambda n: worker.log_event(topic, n))


def start_early(count: int | None, scheduler: str | None, tasks: Sequence[str]) -> None:
    """``--workers N`` (N > 1) given: start the pool's fork server before this process
    imports the analysis, so that the two import at once; ``tasks``: the modules of the
    tasks the pool will run."""
    if count is not None and count > 1 and scheduler is None:
        _start_server(tasks)


@contextmanager
def open_workers(
    count: int | None,
    scheduler: str | None,
    tasks: Sequence[str],
    note: Callable[[str], None] = lambda line: None,
) -> Iterator[Workers]:
    """``--workers`` and ``--scheduler`` (else DASK_SCHEDULER_ADDRESS, unless --workers is
    given): a cluster through its scheduler, or ``count`` processes here (default: the
    cores available; ``tasks``: the modules of the tasks they run, which their fork
    server imports once), or this process for one. ``note``: told of a cluster that has
    no workers yet (the work waits for them, as for batch jobs in a queue)."""
    if scheduler is not None and count is not None:
        raise InputError(
            "--workers and --scheduler: the cluster's workers are its own; give one of them"
        )
    named = f"--scheduler {scheduler}"
    if scheduler is None and count is None:
        scheduler = os.environ.get(SCHEDULER_ENV) or None
        named = f"{SCHEDULER_ENV}={scheduler} (unset it, or give --workers N, to run here)"
    if scheduler is None:
        chosen = count is not None
        count = count or available_cores()
        yield Pool(count, chosen, tasks) if count > 1 else Workers()
        return
    require_extra("cluster", "--scheduler")
    from avoidctl.analysis.sweep.scheduler import connected

    with connected(scheduler, named) as client:
        cluster = Cluster(client, scheduler)
        if not cluster.threads:
            note(
                f"the cluster at {scheduler} has no workers yet: its work waits for them "
                "(Ctrl-C stops it)"
            )
        yield cluster
