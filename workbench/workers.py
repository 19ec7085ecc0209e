"""Worker processes: how many (capped at the tasks and the cores), and a pool that stops at once on Ctrl-C.

``capped_jobs(requested, n_tasks)`` is the number of worker processes a run starts: never more than its
tasks (an idle worker only costs memory) and never more than the cores this process may run on, unless
the environment variable ``WORKBENCH_MAX_JOBS`` raises (or lowers) that second cap (docs/reliability.md).

``process_pool(jobs)`` is a ``ProcessPoolExecutor`` whose workers ignore SIGINT: a Ctrl-C at the terminal
(delivered to the whole process group) reaches only the parent, which cancels the tasks not yet started,
terminates the workers and re-raises ``KeyboardInterrupt``; what was finished before stays written.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

from .errors import WorkbenchError

MAX_JOBS_ENV = "WORKBENCH_MAX_JOBS"
"""Environment variable that replaces the core count as the cap on worker processes (a positive integer)."""
HARD_MAX_JOBS = 1024
"""No run starts more worker processes than this, whatever the environment says."""


def usable_cores() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def core_cap() -> int:
    """The cap on worker processes: ``WORKBENCH_MAX_JOBS`` if set, else the usable cores."""
    raw = os.environ.get(MAX_JOBS_ENV, "").strip()
    if not raw:
        return usable_cores()
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if not 1 <= value <= HARD_MAX_JOBS:
        raise WorkbenchError(f"{MAX_JOBS_ENV}={raw!r}: must be an integer in [1, {HARD_MAX_JOBS}]")
    return value


def capped_jobs(requested: int | None, n_tasks: int) -> int:
    """Worker processes for ``n_tasks`` tasks: ``requested`` (None: all cores) capped at the tasks and the cores."""
    cap = core_cap()
    jobs = cap if requested is None else int(requested)
    if jobs < 1:
        raise WorkbenchError(f"--jobs must be at least 1, not {jobs}")
    return max(1, min(jobs, cap, max(n_tasks, 1)))


def cap_note(requested: int | None, used: int, n_tasks: int) -> str | None:
    """A one-line note when ``requested`` workers were cut to ``used`` (None when nothing was cut)."""
    if requested is None or used >= requested:
        return None
    cap = core_cap()
    limit = f"{MAX_JOBS_ENV}={cap}" if os.environ.get(MAX_JOBS_ENV, "").strip() else f"{cap} usable cores"
    return (f"--jobs {requested} capped at {used} ({n_tasks} task{'s' if n_tasks != 1 else ''} to run, {limit}; "
            f"{MAX_JOBS_ENV} sets the core cap)")


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel every task not started, stop the workers now (not after their current task) and reap them."""
    stop = getattr(pool, "terminate_workers", None)  # Python 3.14
    if stop is not None:
        stop()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown() forgets them
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=10)
    # Python 3.11's exit hook wakes every pool's manager thread without its lock; if that thread is still
    # closing its wakeup pipe, the hook writes to a closed pipe and prints a traceback. Wait for it here.
    if manager is not None:
        manager.join(timeout=10)


@contextmanager
def process_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """A process pool of ``jobs`` workers that ignore SIGINT; on any exception (Ctrl-C included) in the
    ``with`` body the pool is terminated at once and the exception re-raised."""
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)
    try:
        yield pool
    except BaseException:
        terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


@contextmanager
def sigint_ignored_in_children() -> Iterator[None]:
    """Ignore SIGINT while child processes are started (they inherit it across fork and exec, and Python
    keeps an ignored SIGINT ignored): a Ctrl-C then reaches only this process. Restored on exit."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
