"""The golden answers: fixed problems whose answers must be the same on every machine.

See tests/golden_problems.py for the problems and bench/make_golden.py for why and how the file is
regenerated. Search steps, hit steps and candidates are compared exactly, the best error to 1e-12
relative (it comes from the reference rollout, whose forward kinematics is Pinocchio's, outside the
arithmetic contract), and x0, the reported rollout's DEP path and its joint angles bit for bit.
"""

from __future__ import annotations

import json
import math

import pytest

from golden_problems import GOLDEN_FILE, machine, solve

GOLDEN = json.loads(GOLDEN_FILE.read_text())
ENTRIES = {entry["problem"]["name"]: entry for entry in GOLDEN["entries"]}
BEST_ERROR_RTOL = 1e-12


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("golden_arms")


def _mismatches(expected: dict, got: dict) -> list[str]:
    wrong = []
    for key, value in expected.items():
        if key == "best_error":
            if not math.isclose(got[key], value, rel_tol=BEST_ERROR_RTOL, abs_tol=0.0):
                wrong.append(f"best_error: golden {value!r}, here {got[key]!r}")
        elif got.get(key) != value:
            wrong.append(f"{key}: golden {value!r}, here {got.get(key)!r}")
    return wrong


def test_the_golden_file_covers_what_the_contract_promises():
    problems = [entry["problem"] for entry in GOLDEN["entries"]]
    answers = [entry["answer"] for entry in GOLDEN["entries"]]
    assert len(problems) >= 20
    late = [a for a in answers if (a.get("hit_step") or 0) > 200]
    assert len(late) >= 5  # where DEP's chaos amplifies any last-bit difference
    kinds = {(p["kind"], p["objective"] if "objective" in p else None) for p in problems}
    assert {("reach", "first"), ("reach", "fastest"), ("circle", "first"), ("coverage", None)} <= kinds
    assert any(p["dep"]["c_reset"] for p in problems)
    assert any(p["grid"]["sampler"] == "sobol" for p in problems)
    assert any(p["arm"].get("planar", {}).get("plane") == "xz" for p in problems)
    assert {p["engine"] for p in problems} == {"simd", "scalar"}
    for p in problems:  # every parameter stated, so that a change of a default leaves them valid
        assert set(p["dep"]) == {"tau", "kappa", "rho", "h", "c_reset"} and "steps" in p and "tolerance" in p
        if p["kind"] == "circle":
            assert {"omega", "degenerate", "radius"} <= set(p)
    assert {p["degenerate"] for p in problems if p["kind"] == "circle"} == {"miss", "hold"}


@pytest.mark.parametrize("name", list(ENTRIES))
def test_golden_answer(name, workdir):
    entry = ENTRIES[name]
    got = solve(entry["problem"], workdir)
    wrong = _mismatches(entry["answer"], got)
    if wrong:
        cause = ("x0 differs: Pinocchio's IK of the start (outside the arithmetic contract) rounded "
                 "differently here, which moves every chaotic trajectory"
                 if got["x0_bits"] != entry["answer"]["x0_bits"] else
                 "x0 is the same: an operation inside the arithmetic contract rounds differently here")
        here = machine()
        made = GOLDEN["made_with"]
        lines = [f"golden problem {name!r} has other answers on this machine ({cause}):", *wrong, "",
                 f"{'':>10}  {'golden file made with':<45}  this machine"]
        lines += [f"{key:>10}  {str(made.get(key)):<45}  {here.get(key)}" for key in sorted(set(made) | set(here))]
        pytest.fail("\n".join(lines), pytrace=False)
