"""Where an experiment's runs execute: a local pool of fresh processes, or an existing Dask distributed cluster.

Local pool. Every run gets a new process from the ``spawn`` context (libsumo holds one simulation per process, and
a fresh interpreter never inherits a parent's SUMO state); at most ``workers`` run at once. The result comes back
over a pipe. A process that dies without answering (a segfault in SUMO, ``os._exit``, the OOM killer) closes
its end of the pipe, and its run is reported as failed with the exit code or signal, while the other runs go
on. This is why the pool is not :class:`concurrent.futures.ProcessPoolExecutor`: when one of its workers dies
it marks the whole pool broken and fails every run in flight, not only the one that crashed.

Dask. ``run_dask`` connects a :class:`dask.distributed.Client` to a running scheduler and submits every run as
a task (``pure=False``). Dask's worker processes run tasks one after another: run them with one thread per
worker (``threads_per_worker=1``), since libsumo holds one simulation per process. A worker that dies is
restarted by its nanny and its task retried (up to Dask's ``allowed-failures``), then reported as failed.

In both cases the callback ``on_outcome`` is called in the parent, in completion order, as each run finishes.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from ecodrive.errors import SimulationError

T = TypeVar("T")
R = TypeVar("R")

JOIN_TIMEOUT_S = 10.0
"""How long to wait for a run's process to exit once its result has arrived, before killing it [s]."""
DASK_CONNECT_TIMEOUT_S = 30.0
"""How long to wait for the Dask scheduler to answer [s]."""


def _child_main(fn: Callable[[Any], Any], task: Any, conn: Connection) -> None:
    """Body of a run's process: compute ``fn(task)`` and send ``(True, result)`` (or ``(False, message)`` if
    it raised) to the parent."""
    try:
        message: tuple[bool, Any] = (True, fn(task))
    except Exception as exc:
        message = (False, f"{type(exc).__name__}: {exc}")
    conn.send(message)
    conn.close()


def describe_exit(exitcode: int | None) -> str:
    """A dead process's exit status in words, e.g. ``"killed by signal SIGKILL"``."""
    if exitcode is None:
        return "still running"
    if exitcode < 0:
        try:
            return f"killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


@dataclass
class _Slot:
    process: Any
    conn: Connection
    task: Any


def run_local(
    tasks: Iterable[T],
    fn: Callable[[T], R],
    workers: int,
    on_outcome: Callable[[T, R | None, str | None], None],
) -> None:
    """Run ``fn(task)`` for every task, each in its own spawned process, ``workers`` at a time.

    ``fn`` must be importable by name (a module-level function) and its result picklable. ``on_outcome(task,
    result, None)`` is called for a result, ``on_outcome(task, None, message)`` when ``fn`` raised or its
    process died without answering. On any exception in the parent (e.g. ``KeyboardInterrupt``) the running processes are killed.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1 (got {workers})")
    ctx = mp.get_context("spawn")
    pending = deque(tasks)
    running: dict[Connection, _Slot] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                task = pending.popleft()
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child_main, args=(fn, task, send), daemon=True)
                proc.start()
                send.close()  # the child holds the only write end: its death reads as EOF here
                running[recv] = _Slot(proc, recv, task)
            for conn in wait(list(running)):
                assert isinstance(conn, Connection)
                slot = running.pop(conn)
                try:
                    answered, payload = conn.recv()
                except (EOFError, OSError):
                    answered, payload = None, None
                conn.close()
                slot.process.join(JOIN_TIMEOUT_S)
                if slot.process.is_alive():
                    slot.process.kill()
                    slot.process.join()
                if answered is None:
                    died = f"the run's worker process died ({describe_exit(slot.process.exitcode)})"
                    on_outcome(slot.task, None, died)
                elif answered:
                    on_outcome(slot.task, payload, None)
                else:
                    on_outcome(slot.task, None, str(payload))
    finally:
        for slot in running.values():
            if slot.process.is_alive():
                slot.process.kill()
        for slot in running.values():
            slot.process.join()
            slot.conn.close()


def run_dask(
    tasks: Iterable[T],
    fn: Callable[[T], R],
    address: str,
    on_outcome: Callable[[T, R | None, str | None], None],
    key_of: Callable[[T], str] | None = None,
    connect_timeout_s: float = DASK_CONNECT_TIMEOUT_S,
) -> int:
    """Run ``fn(task)`` for every task on the Dask cluster whose scheduler listens at ``address``.

    ``on_outcome`` as in :func:`run_local`; a task that raises on the cluster (e.g. ``KilledWorker``) is
    reported with its message. ``key_of(task)`` names the task in Dask's dashboard; ``connect_timeout_s`` is how long
    to wait for the scheduler [s]. Returns the number of
    workers the cluster had when the runs started. Raises ``SimulationError`` if the scheduler cannot be reached.
    """
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - dask[distributed] is a dependency
        raise SimulationError(f"--scheduler needs dask[distributed] ({exc})") from None
    try:
        client = Client(address, timeout=connect_timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SimulationError(f"cannot connect to the Dask scheduler at {address!r}: {exc}") from None
    futures: dict[Any, T] = {}
    try:
        n_workers = len(client.scheduler_info().get("workers", {}))
        import uuid

        batch = uuid.uuid4().hex[:8]
        for i, task in enumerate(tasks):
            name = key_of(task) if key_of is not None else f"run-{i}"
            fut = client.submit(fn, task, pure=False, key=f"ecodrive-{name}-{batch}")
            futures[fut] = task
        for fut in as_completed(list(futures), loop=client.loop):
            task = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:
                on_outcome(task, None, f"the run failed on the Dask cluster: {type(exc).__name__}: {exc}")
            else:
                on_outcome(task, result, None)
            fut.release()
        return n_workers
    finally:
        if futures:
            client.cancel(list(futures))
        client.close()
