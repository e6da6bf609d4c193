"""Where a study's runs execute: in this process, in a pool of processes, or on a Dask cluster.

    workers = check_workers(workers, dask_address, error=SweepError)
    desc = execute(tasks, run_task, on_done, workers=workers, dask_address=None, retries=1)

The sweep (:mod:`orchestrate.studies.sweep`), the robustness study and the tuning search run their
tasks through :func:`execute`. Each executor calls ``on_done(record)`` as runs finish (in any
order); a run that raised is recorded by :func:`record_exception`, a worker that died is retried alone
(:func:`failed_record` after the last attempt). The workers reuse their plant between runs
(:func:`worker_plant`) and remove its extracted folder when they are ended (SIGTERM; on Dask the
plugin of :mod:`orchestrate.studies.dask_worker`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import uuid
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Sequence

from orchestrate.checks import check_int
from orchestrate.errors import WmrCosimError, first_line, signals_blocked
from orchestrate.plant.adapter import open_plant

__all__ = ["ExecutorError", "check_workers", "plan", "execute", "execute_inline", "execute_processes",
           "execute_dask", "worker_plant", "worker_init", "remove_plant_folders", "stop_workers",
           "failed_record", "record_exception"]


class ExecutorError(WmrCosimError, ValueError):
    """The executor cannot run (a bad worker count, an unreachable Dask scheduler)."""


def check_workers(workers: Any, dask_address: str | None, error: type[Exception] = ExecutorError) -> int:
    """The number of worker processes: ``workers`` checked (an integer >= 0; None: the CPU count).

    Parameters
    ----------
    workers : int or None
        Processes (0: this process).
    dask_address : str or None
        The Dask scheduler; it cannot run with ``workers == 0``.
    error : exception class
        Raised with one line when ``workers`` is not a count or contradicts ``dask_address``.

    Returns
    -------
    int
    """
    if workers is None:
        workers = os.cpu_count() or 1
    workers = check_int(workers, "workers", low=0, error=error)
    if dask_address is not None and workers == 0:
        raise error("workers=0 (in-process) cannot be combined with a Dask cluster")
    return workers


def plan(n_tasks: int, workers: int, dask_address: str | None = None, *, inline_single: bool = True) -> str:
    """Which executor :func:`execute` uses: ``"dask <address>"``, ``"in-process"`` or ``"processes x<n>"``.

    Parameters
    ----------
    n_tasks : int
        The tasks to run.
    workers : int
        Processes (:func:`check_workers`); 0 (or less) runs in this process.
    dask_address : str or None
        A Dask scheduler (wins over ``workers``).
    inline_single : bool
        One task runs in this process (no pool to spawn for it).

    Returns
    -------
    str
    """
    if dask_address is not None:
        return f"dask {dask_address}"
    if workers <= 0 or (inline_single and n_tasks == 1):
        return "in-process"
    return f"processes x{min(workers, n_tasks)}"


def execute(tasks: Sequence[dict[str, Any]], fn: Callable[[dict[str, Any]], dict[str, Any]],
            on_done: Callable[[dict[str, Any]], None], *, workers: int, dask_address: str | None = None,
            retries: int = 1, inline_single: bool = True, error: type[Exception] | None = None) -> str:
    """Run ``fn`` on every task on the executor :func:`plan` names; ``on_done(record)`` as each finishes.

    Parameters
    ----------
    tasks : sequence of dict
        Each with an ``index``.
    fn : callable
        A task's run (picklable by reference: a module-level function).
    on_done : callable
        Called in this process with each record (``fn``'s, or :func:`failed_record`'s).
    workers, dask_address, inline_single
        As :func:`plan`.
    retries : int
        Further attempts of a task whose worker died.
    error : exception class or None
        Raised when the Dask scheduler cannot be reached.

    Returns
    -------
    str
        The executor that ran them, e.g. ``"processes x2"`` or ``"dask tcp://...:8786 x4"``.
    """
    kind = plan(len(tasks), workers, dask_address, inline_single=inline_single)
    if dask_address is not None:
        return execute_dask(tasks, fn, on_done, dask_address, workers or 1, retries, error)
    if kind == "in-process":
        return execute_inline(tasks, fn, on_done)
    return execute_processes(tasks, fn, on_done, min(workers, len(tasks)), retries)


#: The plants of this process by FMU path: opened (extracted) once, their instance reset between runs
#: (the sweep's and the tuning's runs; the worker's SIGTERM handler releases them).
PLANTS: dict[str, Any] = {}


def worker_plant(path: str):
    """The plant for ``path`` in this process: extracted and loaded at the first run, then reused --
    each run resets the kept instance (``fmi2Reset``/``fmi3Reset``) instead of unzipping the FMU,
    loading its library and re-reading every function signature (tested: the same records)."""
    plant = PLANTS.get(path)
    if plant is None:
        with signals_blocked():     # a SIGTERM while the FMU is extracted is handled once it is in PLANTS
            plant = PLANTS[path] = open_plant(path)
        plant.keep_instance = True
    return plant


def failed_record(task: dict[str, Any], reason: str, attempts: int) -> dict[str, Any]:
    """The record of a run that did not finish: ``status`` ``failed: <reason>``, not converged."""
    return {"index": task["index"], "task": task, "status": f"failed: {reason}", "converged": False,
            "settling_time_s": None, "attempts": attempts}


def record_exception(task, exc: BaseException, attempts: int) -> dict[str, Any]:
    """:func:`failed_record` naming the exception a run raised (its type and first line)."""
    msg = first_line(exc)
    return failed_record(task, f"{type(exc).__name__}: {msg}", attempts)


def execute_inline(tasks, fn, on_done) -> str:
    """Run ``fn`` on each task in this process, in order; ``"in-process"``."""
    for task in tasks:
        try:
            on_done(fn(task) | {"attempts": 1})
        except Exception as exc:  # noqa: BLE001 -- recorded, the sweep goes on
            on_done(record_exception(task, exc, 1))
    return "in-process"


def worker_init() -> None:
    """In a worker: SIGINT (a Ctrl-C reaches the whole process group) is the sweep's to handle, not the
    run's; SIGTERM (the sweep ending its workers) removes the worker's extracted FMUs, then exits."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, worker_terminated)


def worker_terminated(signum, frame) -> None:
    # a second SIGTERM (the pool's shutdown sends one too) would re-enter this handler and exit
    # in the middle of the first one's folder removal: ignored from here on
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # only the folders: the handler runs between two bytecodes of a run, whose instance freeing it
    # (fmiFreeInstance mid-run) could crash the process before the folders are gone; the process exits
    remove_plant_folders()
    os._exit(128 + signum)


def remove_plant_folders() -> None:
    """Remove this worker's extracted plant FMUs, without freeing their instances (a Dask worker's task
    thread may be inside ``doStep``; the library stays mapped until the process exits)."""
    for plant in list(PLANTS.values()):
        try:
            plant._finalizer()      # the plant's weakref.finalize: shutil.rmtree of its folder, once
        except Exception:  # noqa: BLE001 -- exiting anyway
            pass


@contextlib.contextmanager
def workers_end_with(pool: ProcessPoolExecutor):
    """On a signal (or any exception) in the sweep, the pool's queued runs are dropped and its workers end now."""
    try:
        yield
    except BaseException:
        stop_workers(pool)
        raise


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Drop the pool's queued runs and end its worker processes (SIGTERM, then wait up to 5 s each)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        p.terminate()
    for p in procs:
        p.join(5)


def execute_processes(tasks, fn, on_done, workers: int, retries: int) -> str:
    """Run the tasks in ``workers`` spawned processes (at most ``workers + 1`` queued); a task whose
    worker died is retried alone up to ``retries`` times in a one-process pool; ``"processes x<workers>"``."""
    ctx = multiprocessing.get_context("spawn")
    pending = deque(tasks)
    suspects: list[dict[str, Any]] = []
    while pending:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init) as pool, \
                workers_end_with(pool):
            inflight: dict[Any, dict[str, Any]] = {}
            broken = False
            while (pending and not broken) or inflight:
                while pending and not broken and len(inflight) < workers + 1:
                    task = pending.popleft()
                    try:
                        inflight[pool.submit(fn, task)] = task
                    except BrokenProcessPool:   # a worker died since the last wait(): the task never ran
                        pending.appendleft(task)
                        broken = True
                if not inflight:
                    break
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    broken = True
                    done, _ = wait(inflight)  # every other in-flight run fails with the pool
                for f in done:
                    task = inflight.pop(f)
                    exc = f.exception()
                    if isinstance(exc, BrokenProcessPool):
                        suspects.append(task)
                    elif exc is not None:
                        on_done(record_exception(task, exc, 1))
                    else:
                        on_done(f.result() | {"attempts": 1})
    # suspects: one at a time in a one-process pool, so a death is theirs
    pool = None
    try:
        for task in sorted(suspects, key=lambda t: t["index"]):
            for attempt in range(2, retries + 2):
                if pool is None:
                    pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=worker_init)
                fut = pool.submit(fn, task)
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    pool.shutdown(wait=True)
                    pool = None
                    if attempt == retries + 1:
                        on_done(failed_record(task, f"worker process died in each of {attempt} attempts", attempt))
                    continue
                on_done(record_exception(task, exc, attempt) if exc is not None else fut.result() | {"attempts": attempt})
                break
            else:
                if retries == 0:
                    on_done(failed_record(task, "worker process died", 1))
    except BaseException:
        if pool is not None:
            stop_workers(pool)
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    return f"processes x{workers}"


def execute_dask(tasks, fn, on_done, address: str, workers: int, retries: int,
                 error: type[Exception] | None = None) -> str:
    """Run the tasks on the Dask scheduler at ``address`` (``"local"``: an embedded ``LocalCluster`` of
    ``workers`` single-threaded processes); a task whose worker was killed is retried up to
    ``retries`` times; ``"dask <address> x<workers>"``. ``error``: raised when the scheduler cannot be
    reached (default :class:`ExecutorError`)."""
    import dask
    from dask.distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    cluster = None
    if address == "local":
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            # no dashboard, and the scheduler's HTTP server on a free port: with dashboard_address=None it
            # still binds 8787, and a second cluster on the machine printed a 4-line "Port 8787 is
            # already in use" warning
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", scheduler_kwargs={"dashboard": False}, silence_logs=40)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=30)
        except (OSError, TimeoutError, ValueError) as exc:
            raise (error or ExecutorError)(f"cannot connect to the Dask scheduler at {address}: {first_line(exc)}") from None
    token = uuid.uuid4().hex[:8]
    suspects = []
    try:
        from orchestrate.studies.dask_worker import RemovePlantFolders

        client.register_plugin(RemovePlantFolders(remove_plant_folders))
        futures = {client.submit(fn, t, key=f"wmr-sweep-{token}-{t['index']}-1", pure=False): t for t in tasks}
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                on_done(fut.result() | {"attempts": 1})
            except KilledWorker:
                suspects.append(task)
            except Exception as exc:  # noqa: BLE001
                on_done(record_exception(task, exc, 1))
            fut.release()
        for task in sorted(suspects, key=lambda t: t["index"]):
            for attempt in range(2, retries + 2):
                fut = client.submit(fn, task, key=f"wmr-sweep-{token}-{task['index']}-{attempt}", pure=False)
                try:
                    on_done(fut.result() | {"attempts": attempt})
                    break
                except KilledWorker:
                    if attempt == retries + 1:
                        on_done(failed_record(task, f"worker process died in each of {attempt} attempts (KilledWorker)", attempt))
                except Exception as exc:  # noqa: BLE001
                    on_done(record_exception(task, exc, attempt))
                    break
            else:
                if retries == 0:
                    on_done(failed_record(task, "worker process died (KilledWorker)", 1))
        desc = f"dask {client.scheduler.address} x{len(client.scheduler_info().get('workers', {}))}"
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return desc
