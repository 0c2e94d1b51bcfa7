"""The arithmetic contract holds on every machine: no CPU-, BLAS- or libm-dependent operation feeds
a DEP state, a driver output, a task error or a success decision (see :mod:`dep_arm.numerics.fixed_order`).

The scan reads the contract's modules (AST, not imports) and fails, with file and line, on:

* ``@`` (a BLAS product; its rounding depends on the CPU and the BLAS build);
* reductions whose order numpy or BLAS choose: ``dot``, ``norm``, ``sum``, ``mean``, ``hypot``, … ;
* libm's and numpy's transcendental functions (``math.sin``, ``np.tanh``, …: glibc picks FMA
  variants at run time, numpy SVML on AVX-512); the project has its own in ``search.fastmath``;
* a power with a fractional exponent (``x ** 0.5`` is libm's ``pow``, not the correctly rounded sqrt).

Elementwise +, −, ×, ÷ and sqrt are correctly rounded by IEEE 754 and allowed.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "dep_arm"

#: Modules whose arithmetic is the contract (relative to src/dep_arm).
CONTRACT_MODULES = (
    "dep.py",
    "dep_kernel.py",
    "rules.py",
    "engine/null_models.py",
    "drivers.py",
    "tasks.py",
    "rollout.py",
    "numerics/fixed_order.py",
    "numerics/scalar_math.py",
    "search/search.py",
    "engine/scalar.py",
    "search/samplers.py",
    "search/grid.py",
    "engine/simd/circle.py",
    "engine/simd/inputs.py",
    "engine/simd/kinematics.py",
    "engine/simd/lanes.py",
    "engine/simd/reach.py",
    "engine/simd/stages.py",
    "kinematics/chain.py",
    "engine/scalar_coverage.py",
    "engine/simd/coverage.py",
    "engine/simd/dep_only.py",
    "engine/trajectory.py",
    "engine/simd/replay.py",
    "engine/simd/replay_stages.py",
    "robustness.py",
    "coverage/map.py",
    "body/dynamics.py",
    "body/kernel.py",
    "body/model.py",
    "envs/_kernel.py",
    "envs/problem.py",
    "envs/circle.py",
    "census/kernel.py",
)

#: Functions of those modules outside the contract, and why. Each is a test oracle or display code:
#: nothing a search, a task or a coverage map decides goes through it.
OUTSIDE_CONTRACT = {
    ("kinematics/chain.py", "rotation"): "Rodrigues' matrix for the readable FK oracle of the tests",
    ("kinematics/chain.py", "chain_position_reference"): "the readable FK oracle of the tests",
    ("engine/simd/replay_stages.py", "_libm_tanh_rows"): "the 'tanh' perturbation: libm's tanh on purpose",
    ("census/kernel.py", "_log_growth"): "the Lyapunov exponent's log growth: a report, never a DEP state",
}

REDUCTIONS = {"dot", "vdot", "inner", "matmul", "einsum", "tensordot", "norm", "sum", "nansum", "mean",
              "nanmean", "average", "prod", "std", "var", "trace", "hypot", "fsum"}
TRANSCENDENTAL = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
                  "acosh", "atanh", "arcsin", "arccos", "arctan", "arctan2", "arcsinh", "arccosh", "arctanh",
                  "exp", "exp2", "expm1", "log", "log1p", "log2", "log10", "pow", "power", "float_power",
                  "cbrt", "erf", "erfc", "gamma", "lgamma"}
MATH_MODULES = {"math", "np", "numpy", "cmath"}


def _fractional(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and isinstance(node.value, float) and not node.value.is_integer()


def forbidden_operations(source: str, filename: str = "<source>", skip_functions=()) -> list[str]:
    """``"file:line: what"`` for every operation outside the arithmetic contract in ``source``."""
    tree = ast.parse(source, filename)
    # The project's own functions (defined here or imported from dep_arm) may share a name with a
    # forbidden one: dep_arm.numerics.fixed_order.dot, fastmath's tanh imported as ``tanh``.
    own = {node.name for node in tree.body if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dep_arm"):
            own.update(alias.asname or alias.name for alias in node.names)
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in skip_functions:
            skipped.update(id(inner) for inner in ast.walk(node))
    found = []

    def report(node, what):
        found.append(f"{filename}:{node.lineno}: {what}")

    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.MatMult):
            report(node, "'@' (a BLAS product: its rounding depends on the CPU and BLAS build)")
        elif isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(node.op, ast.Pow) and _fractional(
                node.right if isinstance(node, ast.BinOp) else node.value):
            report(node, "'**' with a fractional exponent (libm pow; use math.sqrt)")
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else None
            owner = func.value.id if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) else None
            if isinstance(func, ast.Name) and name in own or owner in own:
                continue
            if name in REDUCTIONS:
                report(node, f"{name}() (an order numpy/BLAS choose; use dep_arm.numerics.fixed_order)")
            elif name in TRANSCENDENTAL and (owner in MATH_MODULES or isinstance(func, ast.Name)):
                report(node, f"{owner + '.' if owner else ''}{name}() (libm/numpy: use dep_arm.numerics.fastmath)")
        elif isinstance(node, ast.ImportFrom) and node.module in MATH_MODULES | {"numpy.linalg"}:
            for alias in node.names:
                if alias.name in REDUCTIONS | TRANSCENDENTAL:
                    report(node, f"from {node.module} import {alias.name}")
    return found


@pytest.mark.parametrize("module", CONTRACT_MODULES)
def test_contract_modules_use_only_fixed_order_arithmetic(module):
    path = PACKAGE / module
    skip = {name for (where, name) in OUTSIDE_CONTRACT if where == module}
    problems = forbidden_operations(path.read_text(), f"src/dep_arm/{module}", skip)
    assert not problems, "operations outside the arithmetic contract:\n" + "\n".join(problems)


def test_every_module_that_defines_kernels_is_scanned():
    from dep_arm.numerics.kernel_cache import KERNEL_SOURCES

    unscanned = set(KERNEL_SOURCES) - set(CONTRACT_MODULES) - {
        "numerics/jit.py",  # numba options
        "numerics/fastmath.py",  # the project's own sin, cos, tanh, acos: tested against the truth
        "engine/simd/__init__.py",  # docstring and exports
        "engine/simd/noise.py",  # sensor noise through libm's log: a perturbation, outside on purpose
    }
    assert not unscanned


@pytest.mark.parametrize("planted, what", [
    ("b2 = float(new @ new)", "'@'"),
    ("d = np.linalg.norm(ee - target, axis=1)", "norm()"),
    ("m = np.mean(window)", "mean()"),
    ("m = window.sum() / T", "sum()"),
    ("r = np.hypot(u, v)", "hypot()"),
    ("y = np.tanh(z)", "np.tanh()"),
    ("a = math.acos(u)", "math.acos()"),
    ("s = norm2 ** 0.5", "'**'"),
    ("from math import cos", "import cos"),
])
def test_the_scan_reports_a_planted_operation_with_its_line(planted, what):
    source = f"import math\nimport numpy as np\n\n\ndef elbow_angle(new):\n    {planted}\n"
    problems = forbidden_operations(source, "drivers.py")
    assert len(problems) == 1 and problems[0].startswith("drivers.py:6: ") and what in problems[0]


def test_the_scan_allows_elementwise_arithmetic_sqrt_and_the_projects_own_functions():
    source = ("import math\nimport numpy as np\nfrom dep_arm.numerics.fixed_order import dot\n"
              "from dep_arm.numerics.fastmath import reference_tanh as tanh\n\n\ndef f(a, b, x):\n"
              "    c = a * b + x / 2 - a ** 2 + dot(a, b) + tanh(x)\n    d = math.sqrt(c) + np.sqrt(a)\n"
              "    return np.outer(a, b), d, math.fmod(x, 1.0)\n")
    assert forbidden_operations(source) == []
