"""How long a sweep and a long reach take to stop on SIGINT and SIGTERM, where that time goes, and what
they leave running; against an older revision's stop path in the same run.

A sweep: ``dep-arm sweep`` on 40 small coverage tasks on its own local Ray; the signal is sent once
the first part exists (an observable event). A long reach: ``dep-arm reach --sampler random
--candidates 16000000 --steps 1000000000`` (hours of work); the signal is sent at a seeded random
time 0.3-6 s after the start, the same times for both revisions, so that imports, the candidates'
draw and the kernel are all hit. Each stop is timed from the signal to the process' exit, and
split by the lines on stderr: to the sweep's "stopped with ..." line (the driver noticing and writing
the manifest), to the last line ("interrupted" / "terminated"), to the exit. "left" counts the
processes below the command (Ray's GCS, raylet, agents, workers) still alive 1 s after its exit
(they are killed then, by pid).

The baseline (``--baseline REV``, default the commit before the fast stop) runs from a copy of that
revision's ``src`` and ``cli`` on PYTHONPATH, with the same interpreter and installed libraries.
Writes docs/results/sweep-stop.json. Run: ``python bench/bench_sweep_stop.py [--tries N] [--baseline REV]``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import statistics
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BASELINE = "d9681b6"
SPEC = ('kind = "coverage"\n[options]\nresolution = 0.1\ntolerances = [0.05]\nsteps = 3000\ngrid_size = 4\n'
        "[axes]\nkappa = [2.0, 2.5]\n[starts]\nrandom = 20\nseed = 1\n")
REACH = ["reach", "--start", "0.6,0.3", "--target", "-0.5,0.5", "--tolerance", "1e-12", "--steps", "1000000000",
         "--sampler", "random", "--candidates", "16000000", "--no-record"]
WARM_REACH = ["reach", "--start", "0.6,0.3", "--target", "-0.5,0.5", "--tolerance", "1e-12", "--steps", "2000",
              "--sampler", "random", "--candidates", "64", "--no-record"]


def baseline_tree(rev: str) -> Path:
    """PYTHONPATH folder with dep_arm and dep_arm_cli of ``rev`` (kept, so its numba cache stays warm)."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout.strip()
    root = Path(tempfile.gettempdir()) / f"dep_arm-bench-{sha}"
    if not (root / "path").is_dir():
        root.mkdir(exist_ok=True)
        archive = subprocess.run(["git", "archive", "--format=tar", sha, "src", "cli", "urdf"], cwd=REPO,
                                 capture_output=True, check=True).stdout
        with tarfile.open(fileobj=__import__("io").BytesIO(archive)) as tar:
            tar.extractall(root, filter="data")
        (root / "path").mkdir()
        (root / "path" / "dep_arm").symlink_to(root / "src" / "dep_arm")
        (root / "path" / "dep_arm_cli").symlink_to(root / "cli")
    return root / "path"


def environment(path: Path | None) -> dict:
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = str(path)
    return env


def descendants(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                stat = Path(f"/proc/{name}/stat").read_bytes()
            except OSError:
                continue
            fields = stat[stat.rfind(b")") + 2:].split()
            if fields[0] != b"Z":
                children.setdefault(int(fields[1]), []).append(int(name))
    out, level = [], [root]
    while level:
        level = [c for p in level for c in children.get(p, [])]
        out += level
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_bytes().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return False


class Lines:
    """Each stderr line with the time it arrived."""

    def __init__(self, stream):
        self.lines: list[tuple[float, str]] = []
        self.thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self.thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append((time.perf_counter(), line.rstrip("\n")))

    def first(self, text: str, after: float) -> float | None:
        return next((t for t, line in self.lines if t >= after and text in line), None)


def _default_signals() -> None:
    """SIGINT as a terminal gives it: a bench started in the background (``cmd &``) inherits it ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def stop(command: list[str], env: dict, signum: int, ready, delay: float | None = None) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "dep_arm_cli", *command], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_default_signals)
    lines = Lines(proc.stderr)
    if delay is not None:
        time.sleep(delay)  # a bench: the signal's time is the variable here
    else:
        while proc.poll() is None and not ready():
            time.sleep(0.01)
    below = descendants(proc.pid)
    t0 = time.perf_counter()
    proc.send_signal(signum)
    try:
        proc.wait(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    t_exit = time.perf_counter()
    lines.thread.join(timeout=5)
    time.sleep(1.0)
    left = [p for p in below if alive(p)]
    for pid in left:  # this bench's own leftovers
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    last = lines.lines[-1] if lines.lines else (None, "")
    noticed = lines.first("stopped with", t0)
    return {"signal": signal.Signals(signum).name, "stop_s": round(t_exit - t0, 3), "exit": proc.returncode,
            "to_stopped_line_s": None if noticed is None else round(noticed - t0, 3),
            "to_last_line_s": None if last[0] is None or last[0] < t0 else round(last[0] - t0, 3),
            "last_line": last[1], "left_running": len(left), "processes_below": len(below),
            **({} if delay is None else {"signal_after_start_s": round(delay, 3)})}


def sweep_once(env: dict, signum: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        spec, parts = Path(folder) / "spec.toml", Path(folder) / "out" / "parts"
        spec.write_text(SPEC)

        def first_part():
            return parts.is_dir() and any(not p.name.startswith(".") for p in parts.iterdir())

        return stop(["sweep", str(spec), "--out", str(Path(folder) / "out"), "--workers", "2"], env, signum,
                    first_part)


def summary(runs: list[dict]) -> dict:
    stops = [r["stop_s"] for r in runs]
    out = {"tries": len(runs), "median_s": round(statistics.median(stops), 3), "max_s": max(stops),
           "min_s": min(stops), "exits": sorted({r["exit"] for r in runs}),
           "left_running_max": max(r["left_running"] for r in runs)}
    for phase in ("to_stopped_line_s", "to_last_line_s"):
        values = [r[phase] for r in runs if r.get(phase) is not None]
        if values:
            out[f"median_{phase}"] = round(statistics.median(values), 3)
    return out


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tries", type=int, default=10)
    parser.add_argument("--baseline", default=BASELINE, help="the revision whose stop path is the control")
    parser.add_argument("--out", default=str(REPO / "docs" / "results" / "sweep-stop.json"))
    args = parser.parse_args()
    variants = {"this tree": environment(None), f"baseline {args.baseline}": environment(baseline_tree(args.baseline))}
    load = [{"when": "start", "uptime": uptime(), "load_average_1min": os.getloadavg()[0]}]
    for env in variants.values():  # warm the numba caches (the baseline's tree compiles its own)
        subprocess.run([sys.executable, "-m", "dep_arm_cli", *WARM_REACH], env=env, capture_output=True)
        sweep_once(env, signal.SIGINT)
    delays = random.Random(0).sample(range(300, 6000), args.tries)
    runs: dict = {name: {"sweep SIGINT": [], "sweep SIGTERM": [], "reach SIGINT": []} for name in variants}
    for k in range(args.tries):  # interleaved: both revisions see the same load over time
        for name, env in variants.items():
            for signum in (signal.SIGINT, signal.SIGTERM):
                runs[name][f"sweep {signal.Signals(signum).name}"].append(sweep_once(env, signum))
            runs[name]["reach SIGINT"].append(stop(REACH, env, signal.SIGINT, None, delays[k] / 1000))
            print(k, name, {c: r[-1]["stop_s"] for c, r in runs[name].items()}, flush=True)
        load.append({"when": f"after try {k + 1}", "uptime": uptime(), "load_average_1min": os.getloadavg()[0]})
    new, old = list(variants)
    table = {name: {c: summary(r) for c, r in per.items()} for name, per in runs.items()}
    ratios = {c: round(table[old][c]["median_s"] / table[new][c]["median_s"], 2) for c in table[new]}
    out = {"command": "python bench/bench_sweep_stop.py " + " ".join(sys.argv[1:]), "cpus": os.cpu_count(),
           "load": load, "summary": table, "median_ratio_baseline_over_this_tree": ratios, "runs": runs}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({"summary": table, "ratios": ratios}, indent=1))
    print(args.out)


if __name__ == "__main__":
    main()
