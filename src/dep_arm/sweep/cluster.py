"""Where a sweep's tasks run: a local Ray inside the command, or a cluster at an address; checked up front.

Nothing waits silently. The address is checked before anything else (its form, then whether its head
answers within :data:`CONNECT_TIMEOUT_S`); the request is checked against what the Ray it gets can
place (a task's threads against the largest node's CPUs, ``--workers`` against the CPUs this process
may use), so that a task Ray could never schedule is refused instead of waiting forever with 0 done.
Ray's own log lines (its C++ core's retries, its start-up notes) go to a scratch file, not to the
terminal, unless ``DEP_ARM_DEBUG`` is set (the CLI's ``--debug``). A sweep stopped by a signal takes
its local Ray down at once instead of Ray's own graceful stop (2 s and more on a loaded machine): in
a process that ends at once (the CLI) every process it started is SIGKILLed right before its exit
(:func:`kill_local_ray`); elsewhere the driver disconnects and the processes are killed
(:func:`fast_shutdown`).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import threading

from dep_arm.errors import DepArmError, ParameterError

#: Seconds a cluster's head has to answer before the sweep gives up (exit 2).
CONNECT_TIMEOUT_S = 10.0
_HOST_PORT = re.compile(r"^(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):(?P<port>\d{1,5})$")
ADDRESS_FORMS = "auto (the Ray `ray start` began on this machine) or HOST:PORT of a cluster's head (its GCS port)"


class RayUnavailable(DepArmError):
    """Ray did not start or could not be joined (a loaded machine, a broken install): nothing was created."""


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask, else the machine's)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def check_address(address: str | None) -> tuple[str, int] | None:
    """(host, port) of a HOST:PORT address, None for a local Ray or "auto"; ParameterError for any other form."""
    if address is None or address == "auto":
        return None
    if not isinstance(address, str):
        raise ParameterError("--address", address, f"must be {ADDRESS_FORMS}")
    if address.startswith("ray://"):
        raise ParameterError("--address", address, "is a Ray client address, which a sweep does not use (its driver "
                             f"writes the parts here); give {ADDRESS_FORMS}")
    match = _HOST_PORT.match(address)
    if not match or not 0 < int(match["port"]) < 65536:
        raise ParameterError("--address", address, f"must be {ADDRESS_FORMS}, e.g. 10.0.0.5:6379")
    return match["host"].strip("[]"), int(match["port"])


def check_local_request(workers: int | None, threads: int) -> int:
    """The CPUs of the local Ray for ``workers`` (default: all usable); ParameterError when ``workers`` or
    ``threads`` asks for more CPUs than this process may use."""
    cpus = usable_cpus()
    if workers is not None and workers > cpus:
        raise ParameterError("--workers", workers, f"is more than the {cpus} CPU(s) this process may use; give "
                             f"--workers ≤ {cpus} (or run on a cluster with --address)")
    have = workers or cpus
    if threads > have:
        raise ParameterError("--threads", threads, f"asks {threads} CPUs per task, and the local Ray has {have} "
                             f"({'--workers' if workers else 'the CPUs this process may use'}): no task could "
                             f"ever start; give --threads ≤ {have}")
    return have


def probe(host: str, port: int, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """ParameterError naming --address unless a TCP connection to host:port opens within ``timeout_s``."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return
    except socket.timeout:
        why = f"did not answer within {timeout_s:g} s"
    except OSError as error:
        why = f"cannot be reached ({error.strerror or error})"
    raise ParameterError("--address", f"{host}:{port}", f"{why}: is the cluster's head running there (ray start "
                         "--head) and is this its GCS port?")


@contextlib.contextmanager
def quiet_stderr():
    """Ray's native log lines (file descriptor 2) to a scratch file meanwhile, unless DEP_ARM_DEBUG is set.
    The processes Ray starts meanwhile keep that scratch file as their stderr."""
    if os.environ.get("DEP_ARM_DEBUG"):
        yield
        return
    import sys
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as scratch:
        os.dup2(scratch.fileno(), 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


def start_ray(address: str | None, cpus: int | None, timeout_s: float = CONNECT_TIMEOUT_S):
    """``(ray, owned)``: a local Ray inside this process with ``cpus`` CPUs, or the cluster at ``address``
    (checked by :func:`probe` first); or, when this process already runs Ray (a notebook, the tests), that
    one, which the sweep then leaves running. ParameterError naming --address when no cluster answers."""
    import logging

    import ray

    if ray.is_initialized():
        return ray, False
    where = check_address(address)
    if where is not None:
        probe(*where, timeout_s)
    options = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
    if address is not None:
        # Ray's own default retries a lost head for minutes; a sweep gives up within the stated time.
        os.environ.setdefault("RAY_gcs_rpc_server_reconnect_timeout_s", str(int(max(1, timeout_s))))
    # ray.init installs its own SIGTERM handlers (exit 1 at once, with a stack dump); the caller's (the
    # CLI's: cancel, write the manifest, exit 143) is put back, so a terminated sweep stops as an interrupted one.
    previous = signal.getsignal(signal.SIGTERM) if threading.current_thread() is threading.main_thread() else None
    try:
        with quiet_stderr():
            if address is None:
                ray.init(num_cpus=cpus or usable_cpus(), **options)
            else:
                ray.init(address=address, **options)
    except ConnectionError as error:
        if address is None:
            raise RayUnavailable(f"the local Ray did not start ({_first_line(error)}); nothing was run") from None
        raise ParameterError("--address", address, f"found no Ray cluster ({_first_line(error)}); start one with "
                             "`ray start --head`, or leave --address out for a local Ray") from None
    except Exception as error:  # Ray's own start-up failures (a node that timed out on a loaded machine)
        with contextlib.suppress(Exception):
            ray.shutdown()
        raise RayUnavailable(f"{'the local Ray' if address is None else 'Ray at ' + address} did not start "
                             f"({_first_line(error)}); nothing was run: re-run when the machine is less loaded")
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return ray, True


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return (text[0] if text else type(error).__name__)[:200]


def check_placement(ray, threads: int, workers: int | None, address: str | None) -> int:
    """The CPUs the sweep's tasks may take; ParameterError when a task's ``threads`` exceed every node's CPUs."""
    nodes = [n.get("Resources", {}).get("CPU", 0) for n in ray.nodes() if n.get("Alive")]
    largest = int(max(nodes, default=0))
    if threads > largest:
        raise ParameterError("--threads", threads, f"asks {threads} CPUs per task, and the largest node of "
                             f"{address or 'the local Ray'} has {largest}: no task could ever start; give "
                             f"--threads ≤ {max(largest, 1)}")
    cpus = int(ray.cluster_resources().get("CPU", 1))
    if address is not None and workers:
        cpus = min(cpus, workers)
    return cpus


def fast_shutdown(ray) -> None:
    """``ray.shutdown()`` with the processes this process started SIGKILLed, not stopped gracefully.

    The order matters: the driver's core worker is shut down first (as ``ray.shutdown`` does), since a
    driver whose GCS is killed under it retries for 60 s and then ends the process with exit 1 (measured:
    killing the processes first made a Ctrl-C take 61 s)."""
    try:
        node = ray._private.worker._global_node
        graceful = node.kill_all_processes

        def kill_now(**_options):
            graceful(check_alive=False, allow_graceful=False, wait=False)

        node.kill_all_processes = kill_now
    except Exception:  # no node of its own here (a joined cluster), or another Ray's internals
        pass
    ray.shutdown()


def _descendants(root: int) -> list[tuple[int, int]]:
    """(depth, pid) of every live process below ``root``, from /proc (Linux); [] where there is none."""
    children: dict[int, list[int]] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return []
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                stat = f.read()
        except OSError:  # ended meanwhile
            continue
        fields = stat[stat.rfind(b")") + 2:].split()  # after "pid (comm) ": state, ppid, ...
        if fields and fields[0] != b"Z":
            children.setdefault(int(fields[1]), []).append(int(name))
    out, level = [], [root]
    for depth in range(1, 64):
        level = [c for p in level for c in children.get(p, [])]
        if not level:
            break
        out += [(depth, pid) for pid in level]
    return out


def kill_local_ray() -> None:
    """SIGKILL every process this one started (its local Ray: GCS, raylet, agents, workers), the deepest
    first, so that the raylet and GCS, whose end Ray's core worker in this process watches, go last;
    nothing waits. Ray's agents would otherwise outlive the sweep (measured: ≥ 60 s, retrying a dead
    GCS). Without /proc, Ray's own list of its processes."""
    found = sorted(_descendants(os.getpid()), reverse=True)
    if not found:
        with contextlib.suppress(Exception):
            import ray

            ray._private.worker._global_node.kill_all_processes(check_alive=False, allow_graceful=False, wait=False)
        return
    for _, pid in found:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
