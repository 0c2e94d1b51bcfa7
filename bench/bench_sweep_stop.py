"""How long a sweep takes to stop on SIGINT and SIGTERM (its own local Ray), and whether it says so.

Starts ``dep-arm sweep`` on 40 small coverage tasks, waits for the first part (an observable event,
not a sleep), sends the signal, and times until the process has exited. Writes
docs/results/sweep-stop.json. Run: ``python bench/bench_sweep_stop.py [REPEATS]``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = ('kind = "coverage"\n[options]\nresolution = 0.1\ntolerances = [0.05]\nsteps = 3000\ngrid_size = 4\n'
        "[axes]\nkappa = [2.0, 2.5]\n[starts]\nrandom = 20\nseed = 1\n")


def once(signum: int, folder: Path) -> dict:
    spec, out = folder / "spec.toml", folder / "out"
    spec.write_text(SPEC)
    proc = subprocess.Popen([sys.executable, "-m", "dep_arm_cli", "sweep", str(spec), "--out", str(out),
                             "--workers", "2"], stderr=subprocess.PIPE, text=True)
    parts = out / "parts"
    while proc.poll() is None and not (parts.is_dir() and any(not p.name.startswith(".") for p in parts.iterdir())):
        time.sleep(0.02)
    t0 = time.perf_counter()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    return {"signal": signal.Signals(signum).name, "stop_s": round(time.perf_counter() - t0, 3),
            "exit": proc.returncode, "last_line": err.strip().splitlines()[-1] if err.strip() else ""}


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    runs = []
    for _ in range(repeats):
        for signum in (signal.SIGINT, signal.SIGTERM):
            with tempfile.TemporaryDirectory() as folder:
                runs.append(once(signum, Path(folder)))
                print(runs[-1], flush=True)
    out = {"command": "python bench/bench_sweep_stop.py " + str(repeats), "load_average_1min": os.getloadavg()[0],
           "cpus": os.cpu_count(), "runs": runs}
    path = Path(__file__).resolve().parents[1] / "docs" / "results" / "sweep-stop.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(path)


if __name__ == "__main__":
    main()
