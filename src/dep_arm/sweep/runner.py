"""Running a sweep's tasks on Ray: local by default, a cluster with an address; resumable.

The driver (this process) keeps a bounded window of tasks in flight, and writes each finished task's
part itself (:mod:`.store`): the workers need no access to the sweep folder, so a cluster needs no
shared file system, and a part is written by one process, whole or not at all. A task that raises is
recorded as failed with its message: a dep_arm error (bad input for that task, e.g. a start out of
reach) is deterministic and is not retried; any other exception is retried up to ``retries`` times;
a worker lost (killed, out of memory) is retried by Ray (``max_retries``). The other tasks go on.
On SIGINT or SIGTERM the driver stops within :data:`WAIT_S`, never waiting on a computing task: the
manifest is written, the line saying how many tasks are done and that re-running the same command
resumes is printed, and the exception goes on to the CLI (exit 130 / 143), which ends the process at
once; only then are the processes of a local Ray SIGKILLed (:func:`.cluster.kill_local_ray`), and a
cluster drops a driver gone. No Ray call is made after the signal in that case: Ray's orderly
shutdown took most of a stop (0.2-0.5 s), and cancelling tasks while they finished once crashed its
core worker ("Tried to complete task that was not pending", exit 1 instead of 143). A caller whose
process lives on (Python, a notebook) gets the tasks cancelled and Ray stopped
(:func:`.cluster.fast_shutdown`). Only complete parts exist. Each task's numba kernels run on as many
threads as the CPUs Ray gives it.

Before any of that, in this order, nothing created yet: the spec's cost is estimated and capped
(:mod:`.cost`), its tasks expanded and checked as the commands check them, the request checked
against the CPUs it can have and the cluster reached (:mod:`.cluster`); only then is the folder
made and locked (:mod:`.lock`: one sweep at a time in it).
"""

from __future__ import annotations

import os
import platform
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from dep_arm.errors import DepArmError, ParameterError

#: Ray's own retries of a task whose worker died (system failures, not exceptions).
WORKER_RETRIES = 2
#: Retries of a task that raised an unexpected exception (dep_arm errors are not retried).
DEFAULT_RETRIES = 2
#: Seconds between manifest rewrites while the sweep runs (the parts are the truth meanwhile).
MANIFEST_EVERY_S = 5.0
INSTALL_HINT = "pip install 'dep_arm[distributed]'"


#: Seconds the driver waits for a finished task before it looks at the signals again (a stop's delay).
WAIT_S = 0.1


class _Stop(BaseException):
    """A deferred SIGINT or SIGTERM, raised between Ray calls (:class:`_DeferredSignals`)."""


class _DeferredSignals:
    """SIGINT and SIGTERM noted while the driver waits in Ray, acted on between Ray calls.

    An exception raised by a signal handler inside Ray's native wait came back as a SystemError
    ("returned a result with an exception set") instead of the interrupt, and one inside a part's write
    would cut it short: so the handlers only note the signal; :meth:`check` stops the loop between
    calls, and :meth:`restore` puts the caller's handlers back and re-raises the signal to them (the
    CLI's: KeyboardInterrupt, SIGTERM's exit 143), once the tasks in flight are cancelled.
    """

    def __init__(self):
        self.received: list[int] = []
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(signum) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self.previous[signum] = signal.signal(signum, self._note)

    def _note(self, number, frame) -> None:
        from dep_arm._interrupt import note_signal

        note_signal(number)  # the first signal decides the exit code (dep_arm._interrupt)
        self.received.append(number)

    def check(self) -> None:
        if self.received:
            raise _Stop(self.received[0])

    def restore(self) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}
        if self.received:
            signal.raise_signal(self.received[0])


class DistributedMissing(DepArmError):
    """Ray or pyarrow is not installed."""


@dataclass
class SweepOutcome:
    """What a run of a sweep did: task counts after it, how many it ran, its wall time [s], the CPUs it
    used, and the failures (task key, message)."""

    total: int
    done: int
    failed: int
    ran: int
    wall_s: float
    cpus: int
    failures: list = field(default_factory=list)

    @property
    def pending(self) -> int:
        return self.total - self.done - self.failed


def require_distributed() -> None:
    """DistributedMissing, with the install command, when Ray or pyarrow cannot be imported."""
    for module in ("ray", "pyarrow"):
        try:
            __import__(module)
        except ImportError:
            raise DistributedMissing(f"dep-arm sweep needs Ray and pyarrow ({module} is not installed): "
                                     f"{INSTALL_HINT}") from None


def execute(task, threads: int) -> dict:
    """Run one task here with ``threads`` numba threads: its table and timing, or why it failed."""
    import numba

    from dep_arm.sweep.kinds import run_task

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    where = {"node": platform.node(), "pid": os.getpid(), "threads": numba.get_num_threads()}
    try:
        table = run_task(task)
    except DepArmError as error:
        return {"ok": False, "error": str(error), "retry": False, **where}
    except Exception as error:  # recorded and retried; the sweep goes on
        return {"ok": False, "error": f"{type(error).__name__}: {error}", "retry": True, **where}
    return {"ok": True, "table": table, "elapsed_s": round(time.perf_counter() - t0, 4), **where}


def run_sweep(spec, out: Path | str, *, address: str | None = None, workers: int | None = None, threads: int = 1,
              retries: int = DEFAULT_RETRIES, bar: bool | None = None,
              notice: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run the tasks of ``spec`` not yet done in folder ``out``.

    Args:
        workers: CPUs of the local Ray (default: all this process may use); with ``address``, the most
            tasks × threads in flight (default: the cluster's CPUs).
        threads: numba threads per task, and the CPUs Ray reserves for it.
        retries: re-runs of a task that raised an unexpected exception.
        bar: a progress bar (None: when stderr is a terminal; else a line a minute).
        notice: told what happens (the CLI prints it on stderr).

    Raises:
        ParameterError: a request refused up front (its cost, a value, the address, CPUs it cannot have);
            nothing is created then.
        SweepFolderError: ``out`` holds another spec's sweep, or another sweep is running in it.
    """
    from dep_arm.experiments.study import ensure_out, prepare_out
    from dep_arm.sweep import cluster
    from dep_arm.sweep.cost import check_cost
    from dep_arm.sweep.expand import check_values, expand_tasks
    from dep_arm.sweep.lock import SweepLock

    notice = notice or (lambda line: None)
    require_distributed()
    for name, value in (("--threads", threads), ("--retries", retries + 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(name, value, "must be a whole number ≥ 1" if name == "--threads" else
                                 "must be a whole number ≥ 0")
    cluster.check_address(address)
    # A Ray this process runs already (a notebook, the tests) is used as it is: its CPUs are checked once joined.
    import ray as _ray

    own_ray = address is None and not _ray.is_initialized()
    cpus = cluster.check_local_request(workers, threads) if own_ray else None
    out = prepare_out(out)
    check_values(spec)
    check_cost(spec, cpus or workers or 1, threads)
    tasks = expand_tasks(spec)
    lock = SweepLock(out)
    if out.is_dir():
        holder = lock.busy()
        if holder:
            lock.acquire()  # raises SweepBusy, naming the holder
    created = not out.exists()
    ray = owned = None
    try:
        if not created:  # what is left to do decides whether Ray starts at all
            lock.acquire()
            store, manifest = _open(out, spec, tasks, notice)
            if all(manifest["tasks"][t.key]["status"] == "done" for t in tasks):
                return _finish(store, manifest, tasks, [], notice, None, 0, 0.0)
        ray, owned = cluster.start_ray(address, cpus)
        cpus = cluster.check_placement(ray, threads, workers, address)
        if created:
            ensure_out(out)
            lock.acquire()
            store, manifest = _open(out, spec, tasks, notice)
        return _run(store, manifest, tasks, ray, address, cpus, threads, retries, bar, notice, ensure_out)
    except BaseException as error:
        from dep_arm._interrupt import abandon_process, ends_at_once, first_signal

        # A signal stopped it, also when what ran after the signal raised something else.
        interrupted = not isinstance(error, Exception) or first_signal() is not None
        if interrupted and ends_at_once() and (own_ray or owned):
            # The process ends now (the CLI): its exit kills the local Ray's processes, after every line.
            abandon_process(kill=cluster.kill_local_ray if own_ray else None)
            ray = None
        elif ray is not None and owned:
            try:
                _stop_ray(ray, interrupted)
            except Exception:  # Ray's teardown failing changes nothing about why the sweep stopped
                pass
            ray = None
        raise
    finally:
        if ray is not None and owned:
            _stop_ray(ray, interrupted=False)
        lock.release()
        if created:
            _remove_if_empty(out)


def _open(out, spec, tasks, notice):
    from dep_arm.sweep.store import open_sweep

    return open_sweep(out, spec, tasks, notice)


def _stop_ray(ray, interrupted: bool) -> None:
    """Ray's shutdown in a process that lives on: the driver disconnected first, then Ray's processes
    stopped; after a signal they are killed at once instead of Ray's graceful stop (2 s and more under
    load; :func:`.cluster.fast_shutdown`)."""
    from dep_arm.sweep.cluster import fast_shutdown, quiet_stderr

    with quiet_stderr():
        if interrupted:
            fast_shutdown(ray)
        else:
            ray.shutdown()


def _remove_if_empty(out: Path) -> None:
    """A sweep refused or stopped before its first part leaves no folder: what it made is removed."""
    from dep_arm.sweep.lock import LOCK
    from dep_arm.sweep.store import MANIFEST, PARTS, SweepStore

    store = SweepStore(out)
    if store.parts.is_dir() and any(p for p in store.parts.iterdir() if not p.name.startswith(".")):
        return
    try:
        for name in (MANIFEST, LOCK):
            (out / name).unlink(missing_ok=True)
        if store.parts.is_dir():
            for p in store.parts.iterdir():
                p.unlink(missing_ok=True)
            (out / PARTS).rmdir()
        out.rmdir()
    except OSError:  # something else is there now: leave it
        pass


def _finish(store, manifest, tasks, failures, notice, run, cpus, t0) -> SweepOutcome:
    from dep_arm.sweep.store import counts

    c = counts(manifest)
    if run is None:
        notice(f"sweep: {len(tasks)} tasks, all already done, none to run")
        store.write_manifest(manifest)
        return SweepOutcome(len(tasks), c["done"], c["failed"], 0, 0.0, 0, failures)
    return SweepOutcome(len(tasks), c["done"], c["failed"], run["ran"], time.perf_counter() - t0, cpus, failures)


def _run(store, manifest, tasks, ray, address, cpus, threads, retries, bar, notice, ensure_out) -> SweepOutcome:
    import uuid

    from dep_arm.sweep.progress import SweepProgress
    from dep_arm.sweep.store import counts, utc_now, versions

    entries = manifest["tasks"]
    todo = [t for t in tasks if entries[t.key]["status"] != "done"]
    run = {"id": uuid.uuid4().hex[:12], "started": utc_now(), "address": address or "local",
           "threads_per_task": threads, "ran": 0, "versions": versions()}
    if run["versions"] != manifest["versions"]:  # the same spec, other code: say so, the parts keep their run
        notice(f"sweep: note: the versions differ from those the sweep began with ({manifest['versions']}); "
               "each run's are in manifest.json")
    manifest.setdefault("runs", []).append(run)
    t0 = time.perf_counter()
    done_before = counts(manifest)["done"]
    notice(f"sweep: {len(tasks)} tasks, {done_before} already done, {len(todo)} to run")
    failures: list = []
    ensure_out(store.parts)
    store.write_manifest(manifest)
    progress = SweepProgress(len(tasks), done_before, bar=bar)
    try:
        _run_on_ray(ray, todo, entries, store, manifest, address, cpus, threads, retries, progress, failures, run,
                    notice)
    finally:
        progress.close()
        run.update(finished=utc_now(), wall_s=round(time.perf_counter() - t0, 3), cpus=cpus)
        try:
            store.write_manifest(manifest)
        except DepArmError:  # a full disk: the parts are the truth, and the error that stopped the run goes on
            pass
        finally:
            if run.get("outcome") != "complete":  # said once the manifest is on disk (or could not be)
                c = counts(manifest)
                notice(f"sweep: stopped with {c['done']} of {len(tasks)} tasks done ({run.get('lost_in_flight', 0)} "
                       "in flight lost); re-running the same command resumes")
    return _finish(store, manifest, tasks, failures, notice, run, cpus, t0)


def _run_on_ray(ray, todo, entries, store, manifest, address, cpus, threads, retries, progress, failures, run,
                notice) -> None:
    from dep_arm.sweep.store import counts, utc_now

    inflight: dict = {}
    signals = _DeferredSignals()
    try:
        slots = max(1, cpus // threads)
        notice(f"sweep: running on {'a local Ray' if address is None else address} with {cpus} CPUs, "
               f"{slots} tasks at a time × {threads} numba thread(s)")
        remote = ray.remote(num_cpus=threads, max_retries=WORKER_RETRIES)(execute)
        queue, attempts = list(todo), {}
        last_manifest = time.monotonic()

        def submit():
            while queue and len(inflight) < 2 * slots:  # two per slot: a worker never waits for the driver
                task = queue.pop(0)
                attempts[task.key] = attempts.get(task.key, 0) + 1
                entries[task.key].update(status="running")
                inflight[remote.remote(task, threads)] = task

        submit()
        while inflight:
            ready, _ = ray.wait(list(inflight), num_returns=1, timeout=WAIT_S)
            signals.check()
            for ref in ready:
                task = inflight.pop(ref)
                entry = entries[task.key]
                entry["attempts"] = entry.get("attempts", 0) + 1
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as error:  # the worker was lost after Ray's own retries
                    result = {"ok": False, "error": f"worker lost: {type(error).__name__}: {error}", "retry": False}
                if result["ok"]:
                    record = {"elapsed_s": result["elapsed_s"], "node": result["node"],
                              "threads": result["threads"], "rows": result["table"].num_rows, "finished": utc_now()}
                    store.write_part(task.key, result["table"], record)
                    entry.update(record, status="done")
                    entry.pop("error", None)
                    run["ran"] += 1
                elif result["retry"] and attempts[task.key] <= retries:
                    entry.update(status="pending", error=result["error"])
                    queue.append(task)
                else:
                    entry.update(status="failed", error=result["error"])
                    failures.append((task.key, result["error"]))
                    run["ran"] += 1
                signals.check()
            submit()
            c = counts(manifest)
            progress.update(c["done"], c["failed"])
            if time.monotonic() - last_manifest >= MANIFEST_EVERY_S:
                store.write_manifest(manifest)
                last_manifest = time.monotonic()
        run.update(outcome="complete")
    except BaseException:
        from dep_arm._interrupt import ends_at_once

        for task in inflight.values():
            entries[task.key].update(status="pending")
        run.update(outcome="interrupted", lost_in_flight=len(inflight))
        if not ends_at_once():  # a process that lives on frees the CPUs now; one that ends leaves it to its exit
            for ref in inflight:
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # already finished or its worker gone: nothing to stop
                    pass
        raise
    finally:
        for entry in entries.values():
            if entry.get("status") == "running":
                entry["status"] = "pending"
        signals.restore()  # and a signal that stopped the loop goes on to the caller's handler (exit 130 / 143)
