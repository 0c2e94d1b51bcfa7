"""The CPU seconds an atlas build spends, by process: its Ray workers' tasks against everything else.

Usage: python bench/bench_atlas_build.py PID OUT.json

Attached to a running ``dep-arm atlas`` (its process id), every 3 s it sums the user + system CPU
seconds of that process and all its descendants (Ray's GCS, raylet, agents and workers) from
/proc, and rewrites OUT.json with the latest totals; it ends with the process. The workers'
share (processes titled ``ray::execute`` / ``ray::IDLE``: the tasks, with each worker's imports
and kernel loads) against the rest (the driver writing the parts, Ray's own processes) is the
sweep's overhead in CPU terms, which a loaded machine's wall time cannot show. A process's
last sample before it exits counts (up to 3 s of its CPU may be missed). Linux only.
"""

from __future__ import annotations

import json
import os
import sys
import time

WORKER_TITLES = ("ray::execute", "ray::IDLE")


def portable(command: str) -> str:
    """The command line with no path of this machine in it: an installed file named from its
    package (``ray/core/src/ray/raylet/raylet``), the environment's own files from its root
    (``bin/python``), the working tree's files from the tree (``.venv/bin/dep-arm``)."""
    def one(token: str) -> str:
        if not token.startswith("/"):
            return token
        if "site-packages/" in token:
            return token.split("site-packages/", 1)[1]
        for root in (os.getcwd(), sys.prefix):
            if token.startswith(root.rstrip("/") + "/"):
                return os.path.relpath(token, root)
        return os.path.basename(token)
    return " ".join(one(t) for t in command.split(" "))


def _processes() -> dict:
    """pid → (parent pid, CPU seconds, command line) of every process readable in /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as f:
                stat = f.read()
            with open(f"/proc/{name}/cmdline", "rb") as f:
                command = portable(f.read().replace(b"\0", b" ").decode(errors="replace").strip())[:100]
        except OSError:  # gone meanwhile
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        out[int(name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick, command)
    return out


def main() -> None:
    root, path = int(sys.argv[1]), sys.argv[2]
    seen: dict = {}
    started = time.time()
    while True:
        procs = _processes()
        if root not in procs:
            break
        tree, frontier = set(), {root}
        while frontier:
            tree |= frontier
            frontier = {p for p, (parent, _, _) in procs.items() if parent in frontier and p not in tree}
        for p in tree:
            seen[p] = {"cpu_s": procs[p][1], "command": procs[p][2]}
        total = sum(v["cpu_s"] for v in seen.values())
        workers = sum(v["cpu_s"] for v in seen.values() if v["command"].startswith(WORKER_TITLES))
        with open(path, "w") as f:
            json.dump({"root_pid": root, "sampled_s": round(time.time() - started, 1), "tree_cpu_s": total,
                       "worker_cpu_s": workers, "other_cpu_s": total - workers,
                       "load_average": os.getloadavg(), "processes": seen}, f, indent=1)
        time.sleep(3)


if __name__ == "__main__":
    main()
