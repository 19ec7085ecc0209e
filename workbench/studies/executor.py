"""Run a study's independent tasks: in this process, in local processes, or on a Dask cluster.

``run_tasks(fn, specs, out_dir)`` calls the module-level function ``fn(spec) -> dict`` once per
spec and returns the records in spec order. The parent process writes each finished record to
``out_dir/runs/<key>.json`` atomically (so remote Dask workers need no shared file system), and
with ``resume=True`` a stored record whose spec digest matches is reused instead of recomputed.
Records are JSON round-tripped whichever way they were obtained, so a fresh, a resumed, a
multi-process and a Dask run give identical records (timing fields aside).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..compare import CompareError
from ..compare import prepare_output as _prepare_comparison_output
from ..fileio import jsonable, write_json_atomic
from .tasks import StudyError, spec_digest

RUNS = "runs"
"""Folder (inside a study's output directory) of the one-JSON-per-task records."""


def prepare_output(out_dir: str | Path, force: bool = False, resume: bool = False) -> Path:
    """Make a study's output directory; refuse a non-empty one unless ``force`` or ``resume``.

    The same rules as ``workbench compare`` (``workbench.compare.prepare_output``): ``force`` replaces
    a directory that looks like a study (it has ``study.json``, ``results.csv`` or ``runs/``), never any other.
    """
    out = Path(out_dir)
    if force and _finished(out):  # a finished study whose runs/ was pruned (committed reports)
        (out / RUNS).mkdir(exist_ok=True)
    try:
        return _prepare_comparison_output(out_dir, force=force, resume=resume)
    except CompareError as exc:
        raise StudyError(str(exc).replace("comparison", "study")) from None


def check_output(out_dir: str | Path, force: bool = False, resume: bool = False) -> Path:
    """``prepare_output``'s refusals alone, writing nothing (run before taking the folder's lock)."""
    from ..compare import check_output as _check_comparison_output

    out = Path(out_dir)
    if force and _finished(out):
        return out  # a finished study (perhaps with runs/ pruned): --force replaces it
    try:
        return _check_comparison_output(out_dir, force=force, resume=resume)
    except CompareError as exc:
        raise StudyError(str(exc).replace("comparison", "study")) from None


def _finished(out: Path) -> bool:
    """Whether ``out`` holds a finished study: its study.json, or a Monte Carlo study's summary.csv (the committed
    reports keep the summary and leave study.json out, ``scripts/make_reports.py``)."""
    return (out / "study.json").is_file() or (out / "summary.csv").is_file()


def _record_path(out: Path, key: str) -> Path:
    return out / RUNS / f"{key}.json"


def load_record(out: Path, spec) -> dict | None:
    """The stored record of ``spec``, or None when missing, half-written or made for another spec."""
    try:
        data = json.loads(_record_path(out, spec.key).read_text(encoding="utf-8"))
        if data.get("spec_sha256") != spec_digest(spec):
            return None
        return data["record"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _store(out: Path, spec, record: dict) -> dict:
    record = json.loads(json.dumps(jsonable(record), allow_nan=False))
    write_json_atomic(_record_path(out, spec.key), {"key": spec.key, "spec_sha256": spec_digest(spec),
                                                   "spec": jsonable(spec.to_dict()), "record": record})
    return record


def default_jobs() -> int:
    """All cores of this machine (the CPUs this process may run on), or ``WORKBENCH_MAX_JOBS``."""
    from ..workers import core_cap

    return core_cap()


MAX_TASKS = 100_000
"""Most tasks one study runs (each leaves a small JSON record in runs/); see docs/reliability.md."""
SCHEMES = ("tcp", "tls", "ucx")
"""Dask transports ``--scheduler ADDRESS`` may name (tcp:// is the default for a bare HOST:PORT)."""


def check_scheduler(scheduler: str | None) -> None:
    """Refuse, before any folder is made, a scheduler address that cannot work: an unknown transport, ``tls://``
    without certificates in the Dask configuration, ``ucx://`` without its package, a malformed address."""
    if scheduler is None or scheduler == "local":
        return
    scheme, sep, rest = scheduler.partition("://")
    if not sep:
        scheme, rest = "tcp", scheduler
    if scheme not in SCHEMES:
        raise StudyError(f"--scheduler {scheduler}: unknown transport {scheme!r}; give tcp://HOST:PORT (or tls://, "
                         "ucx://), or 'local'")
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise StudyError(f"--scheduler {scheduler}: expected {scheme}://HOST:PORT with a port in 1-65535")
    if scheme == "tls":
        import dask

        if not dask.config.get("distributed.comm.tls.client.cert", None):
            raise StudyError(f"--scheduler {scheduler}: a tls:// scheduler needs this client's certificate in the Dask "
                             "configuration (distributed.comm.tls.ca-file, .client.cert, .client.key); see "
                             "docs/reliability.md")
    if scheme == "ucx":
        import importlib.util

        if not any(importlib.util.find_spec(m) for m in ("distributed_ucxx", "ucxx", "ucp")):
            raise StudyError(f"--scheduler {scheduler}: the UCX transport is not installed (pip install "
                             "distributed-ucxx); use tcp://")


def run_tasks(fn: Callable[[Any], dict], specs: Sequence, out_dir: str | Path, jobs: int | None = None,
              scheduler: str | None = None, progress: bool = True, resume: bool = False,
              desc: str = "tasks", stats: dict | None = None) -> list[dict]:
    """Run ``fn`` on every spec (reusing stored records when ``resume``); records in spec order.

    jobs: worker processes (None: all cores; 1 with no scheduler: serial, in this process), capped at the
    tasks left and the cores (``workbench.workers.capped_jobs``; ``WORKBENCH_MAX_JOBS`` sets the core cap).
    scheduler: None for local processes (``concurrent.futures.ProcessPoolExecutor``); ``"local"``
    for a Dask ``LocalCluster`` of ``jobs`` single-threaded worker processes bound to 127.0.0.1 and
    talking TLS with a temporary certificate; or the address of a running Dask scheduler (e.g.
    ``tcp://10.0.0.5:8786``), whose own security is its owner's.
    stats: if given, filled with ``reused`` (records taken from ``out_dir``), ``computed`` and ``jobs``.
    A Ctrl-C cancels what has not started, stops the workers and raises KeyboardInterrupt; every record
    finished before it is stored for ``resume``.
    """
    from tqdm import tqdm

    from ..workers import capped_jobs, process_pool

    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise StudyError("two tasks of the study have the same key")
    if len(specs) > MAX_TASKS:
        raise StudyError(f"{len(specs):,} tasks; a study runs at most {MAX_TASKS:,}")
    check_scheduler(scheduler)
    out = Path(out_dir)
    (out / RUNS).mkdir(parents=True, exist_ok=True)
    records: dict[int, dict] = {}
    todo: list[int] = []
    for i, spec in enumerate(specs):
        done = load_record(out, spec) if resume else None
        if done is not None:
            records[i] = done
        else:
            todo.append(i)
    jobs = capped_jobs(jobs, len(todo)) if scheduler is None or scheduler == "local" else (jobs or 1)
    if stats is not None:
        stats.update(reused=len(records), computed=len(todo), jobs=jobs)
    bar = tqdm(total=len(specs), initial=len(records), desc=desc, unit="task", disable=not progress)
    try:
        if scheduler is not None:
            _run_dask(fn, specs, todo, out, jobs, scheduler, records, bar)
        elif jobs == 1 or len(todo) <= 1:
            for i in todo:
                records[i] = _store(out, specs[i], fn(specs[i]))
                bar.update()
        else:
            from concurrent.futures import as_completed

            with process_pool(jobs) as pool:
                futures = {pool.submit(fn, specs[i]): i for i in todo}
                for fut in as_completed(futures):
                    i = futures[fut]
                    records[i] = _store(out, specs[i], fut.result())
                    bar.update()
    except KeyboardInterrupt:
        raise KeyboardInterrupt(f"{len(records)} of {len(specs)} tasks finished and kept in {out / RUNS}; "
                                "--resume continues") from None
    finally:
        bar.close()
    return [records[i] for i in range(len(specs))]


def _run_dask(fn, specs, todo, out: Path, jobs: int, scheduler: str, records: dict, bar) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
        from distributed.security import Security
    except ImportError:  # pragma: no cover - dask is a dependency
        raise StudyError("--scheduler needs dask[distributed]; pip install 'dask[distributed]'") from None
    from ..workers import sigint_ignored_in_children

    cluster = None
    if scheduler == "local":
        try:
            # TLS with a throw-away self-signed certificate: only this process (which holds the key) can connect
            # to the scheduler and the workers, not another local user; the workers ignore Ctrl-C (this process
            # stops them), so an interrupt prints no worker tracebacks
            with sigint_ignored_in_children():
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, scheduler_port=0, silence_logs=40,
                                       local_directory=str(out / ".dask-scratch"), security=Security.temporary())
        except (RuntimeError, OSError, ImportError) as exc:
            shutil.rmtree(out / ".dask-scratch", ignore_errors=True)
            raise StudyError(f"--scheduler local: cannot start a Dask LocalCluster: {exc}") from None
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=20)
        except Exception as exc:  # noqa: BLE001 - any failure to connect is the user's one-line error
            why = " ".join(str(exc).split()) or type(exc).__name__
            raise StudyError(f"--scheduler {scheduler}: cannot connect: {why}") from None
    futures = []
    try:
        if todo:
            futures = client.map(fn, [specs[i] for i in todo], key=[f"{fn.__name__}-{specs[i].key}" for i in todo],
                                 pure=False)
            index = {f.key: i for f, i in zip(futures, todo, strict=True)}
            for fut in as_completed(futures):
                i = index[fut.key]
                records[i] = _store(out, specs[i], fut.result())
                fut.release()
                bar.update()
    except KeyboardInterrupt:
        client.cancel([f for f in futures if not f.done()])
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
            shutil.rmtree(out / ".dask-scratch", ignore_errors=True)
