"""Regenerate tests/golden_answers.json: the exact answers of the fixed problems in tests/golden_problems.py.

    PYTHONPATH=src python bench/make_golden.py            # writes tests/golden_answers.json
    PYTHONPATH=src python bench/make_golden.py --check    # compares only, writes nothing

Regenerating is a deliberate act. The golden file is the project's promise that every machine gives
the same answers bit for bit; ``tests/test_golden.py`` holds every machine to it. Regenerate only
when the system itself changed on purpose: a new rule or convention of the paper's equations, a new
problem, a changed kernel whose new answers you have explained (say which answers moved, and why, in
the commit message). Never regenerate to make a failing golden test pass on a new machine: that
failure is the bug this file exists to catch (a BLAS product, a libm call, an operation order that
depends on the CPU; see dep_arm.numerics.fixed_order).

The file records the machine it was made on (CPU, its vector extensions, Python, numpy, numba), which
the test prints beside the current machine's on a mismatch.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import golden_problems  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the stored answers, write nothing")
    args = parser.parse_args()
    problems = [*golden_problems.PROBLEMS, golden_problems.COVERAGE]
    entries = []
    with tempfile.TemporaryDirectory() as work:
        for problem in problems:
            t0 = time.perf_counter()
            answer = golden_problems.solve(problem, Path(work))
            entries.append({"problem": problem, "answer": answer})
            summary = {k: answer.get(k) for k in ("found", "search_steps", "hit_step", "best_error")}
            print(f"{time.perf_counter() - t0:6.2f} s  {problem['name']}: "
                  f"{summary if 'cells' not in answer else answer['cells']}")
    golden = {"made_with": golden_problems.machine(), "regenerate_with": "PYTHONPATH=src python bench/make_golden.py",
              "entries": entries}
    path = golden_problems.GOLDEN_FILE
    if args.check:
        stored = json.loads(path.read_text())["entries"]
        moved = [e["problem"]["name"] for e, s in zip(entries, stored) if e != s]
        print("identical" if not moved and len(stored) == len(entries) else f"moved: {moved}")
        return 1 if moved else 0
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(golden, indent=1) + "\n")
    os.replace(tmp, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
