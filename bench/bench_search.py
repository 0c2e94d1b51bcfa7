"""Worst-case C0 grid search: 4096 candidates × 20,000 steps, nothing hits (tol = 1e-12).

Times, for the reach and the circle task on the default 2-link arm:

1. the SIMD engine (``dep_arm.engine.simd``), after a warm-up call so compilation is excluded,
   once on the whole grid and once in chunks of ``search.FASTEST_CHUNK`` (as the search calls it
   for the "fastest" objective);
   for reach also with ``cycles=False``, which simulates every step of every candidate instead
   of finishing those whose DEP state repeats exactly (same results: the raw throughput);
2. a straightforward compiled scalar kernel written below: numba ``prange`` over candidates,
   one candidate per iteration, libm ``math.sin``/``math.cos``/``math.tanh``;
3. a notebook-style numpy loop (numpy 2×2 operations per step, one candidate at a time) on a
   sample of candidates and steps, extrapolated to the grid.

4. the user-facing worst case through the command line (``elapsed_s`` of ``dep-arm reach``) for 5
   starts, plain and with ``--objective robust`` (the engine's cost depends on the start).

Prints Markdown tables. Not part of the unit tests: ``python bench/bench_search.py``
(``--quick`` for 2,000 steps). The machine may be shared: the load average before and after is
printed, and each timing is the best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
import warnings

import numba
import numpy as np

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="nopython is set for njit", category=RuntimeWarning)
    from dep_arm.numerics.jit import parallel_jit, prange
    from dep_arm.engine import simd
    from dep_arm.drivers import JointRange
    from dep_arm.params import DepParams
    from dep_arm.search.search import FASTEST_CHUNK

L1 = L2 = 0.5  # [m], paper §2.3
START = (0.6, 0.3)  # [m]
TAU, KAPPA, RHO, H = 10.0, 2.0, 1e-6, 0.0
OMEGA = 2 * math.pi / 100  # [rad/step], T = 100
DEP = DepParams(tau=TAU, kappa=KAPPA, rho=RHO, h=H)
RADIUS = 0.5  # [m]
TOL = 1e-12  # nothing reaches it: every candidate runs every step
TARGET = np.array([-0.4, 0.5, 0.0])

ARM = (
    np.array([[0.0, 0.0, 0.0], [L1, 0.0, 0.0]]),  # joint_origin
    np.array([np.eye(3), np.eye(3)]),  # joint_rot
    np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]),  # joint_axis
    np.array([0, 1], dtype=np.int64),  # joint_index
    np.array([L2, 0.0, 0.0]),  # ee_offset
)
AXIS_ORIGIN, AXIS_DIR = np.zeros(3), np.array([0.0, 0.0, 1.0])


def inverse_kinematics(x, y, elbow=1.0):
    """Joint angles [rad] of the 2-link arm with its tip at (x, y) [m] (elbow = ±1)."""
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    q2 = elbow * math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    return np.array([q1, q2])


def grid():
    """The paper's 8⁴ candidates, C0[0, 0] slowest (DESIGN.md §4)."""
    g = np.linspace(-1.0, 1.0, 8)
    return np.ascontiguousarray(np.array(np.meshgrid(g, g, g, g, indexing="ij")).reshape(4, -1).T.reshape(-1, 2, 2))


# --------------------------------------------------------------------------- (2) scalar baseline


@parallel_jit
def scalar_reach(C0s, x0, tau, kappa, rho, h, steps, target, tol):
    K = C0s.shape[0]
    hit = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    for k in prange(K):
        xp0, xp1 = x0[0], x0[1]
        x_0, x_1 = x0[0], x0[1]
        xn0, xn1 = x0[0], x0[1]
        c00, c01, c10, c11 = C0s[k, 0, 0], C0s[k, 0, 1], C0s[k, 1, 0], C0s[k, 1, 1]
        for t in range(1, steps + 1):
            new0, new1 = xn0 - x_0, xn1 - x_1
            old0, old1 = x_0 - xp0, x_1 - xp1
            c00 = c00 + (new0 * old0 - c00) / tau
            c01 = c01 + (new0 * old1 - c01) / tau
            c10 = c10 + (new1 * old0 - c10) / tau
            c11 = c11 + (new1 * old1 - c11) / tau
            den = math.sqrt(((c00 * c00 + c01 * c01) + c10 * c10) + c11 * c11) + rho
            y0 = math.tanh((kappa * c00 / den * xn0 + kappa * c01 / den * xn1) + h)
            y1 = math.tanh((kappa * c10 / den * xn0 + kappa * c11 / den * xn1) + h)
            xp0, xp1, x_0, x_1, xn0, xn1 = x_0, x_1, xn0, xn1, y0, y1
            q1, q2 = math.pi * xn0, math.pi * xn1
            px = L1 * math.cos(q1) + L2 * math.cos(q1 + q2)
            py = L1 * math.sin(q1) + L2 * math.sin(q1 + q2)
            d = math.sqrt((px - target[0]) ** 2 + (py - target[1]) ** 2 + target[2] ** 2)
            best[k] = min(best[k], d)
            if d <= tol:
                hit[k] = t
                break
    return hit, best


@parallel_jit
def scalar_circle(C0s, x0, tau, kappa, rho, h, steps, q_start, omega, radius, tol):
    K = C0s.shape[0]
    T = math.ceil(2 * math.pi / omega)
    hit = np.full(K, -1, dtype=np.int64)
    best = np.full(K, np.inf)
    for k in prange(K):
        xp0, xp1 = x0[0], x0[1]
        x_0, x_1 = x0[0], x0[1]
        xn0, xn1 = x0[0], x0[1]
        c00, c01, c10, c11 = C0s[k, 0, 0], C0s[k, 0, 1], C0s[k, 1, 0], C0s[k, 1, 1]
        q2 = q_start[1]
        window = np.zeros(T)
        total = 0.0
        for t in range(1, steps + 1):
            new0, new1 = xn0 - x_0, xn1 - x_1
            old0, old1 = x_0 - xp0, x_1 - xp1
            c00 = c00 + (new0 * old0 - c00) / tau
            c01 = c01 + (new0 * old1 - c01) / tau
            c10 = c10 + (new1 * old0 - c10) / tau
            c11 = c11 + (new1 * old1 - c11) / tau
            den = math.sqrt(((c00 * c00 + c01 * c01) + c10 * c10) + c11 * c11) + rho
            y0 = math.tanh((kappa * c00 / den * xn0 + kappa * c01 / den * xn1) + h)
            y1 = math.tanh((kappa * c10 / den * xn0 + kappa * c11 / den * xn1) + h)
            xp0, xp1, x_0, x_1, xn0, xn1 = x_0, x_1, xn0, xn1, y0, y1
            b2 = (xn0 - x_0) ** 2 + (xn1 - x_1) ** 2
            c2 = (x_0 - xp0) ** 2 + (x_1 - xp1) ** 2
            a2 = (xn0 - xp0) ** 2 + (xn1 - xp1) ** 2
            b, c = math.sqrt(b2), math.sqrt(c2)
            if b >= 1e-12 and c >= 1e-12:
                q2 = math.acos(min(1.0, max(-1.0, (b2 + c2 - a2) / (2.0 * b * c))))
            q1 = q_start[0] + omega * t
            px = L1 * math.cos(q1) + L2 * math.cos(q1 + q2)
            py = L1 * math.sin(q1) + L2 * math.sin(q1 + q2)
            e = (math.sqrt(px * px + py * py) - radius) ** 2
            slot = (t - 1) % T
            total += e - window[slot]  # a running window sum, as the engine keeps it
            window[slot] = e
            if t >= T:
                mse = total / T
                best[k] = min(best[k], mse)
                if mse < tol:
                    hit[k] = t
                    break
    return hit, best


# --------------------------------------------------------------------------- (3) numpy loop


def numpy_reach(C0, x0, steps):
    x_prev, x, x_next, C = x0.copy(), x0.copy(), x0.copy(), C0.copy()
    best = np.inf
    for _ in range(steps):
        C = C + (np.outer(x_next - x, x - x_prev) - C) / TAU
        C_hat = KAPPA * C / (np.linalg.norm(C) + RHO)
        x_prev, x, x_next = x, x_next, np.tanh(C_hat @ x_next + H)
        q = np.pi * x_next
        p = np.array([L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]), 0.0])
        best = min(best, np.linalg.norm(p - TARGET))
    return best


def numpy_circle(C0, x0, q_start, steps):
    T = math.ceil(2 * math.pi / OMEGA)
    x_prev, x, x_next, C = x0.copy(), x0.copy(), x0.copy(), C0.copy()
    q2, errors, best = q_start[1], [], np.inf
    for t in range(1, steps + 1):
        C = C + (np.outer(x_next - x, x - x_prev) - C) / TAU
        C_hat = KAPPA * C / (np.linalg.norm(C) + RHO)
        x_prev, x, x_next = x, x_next, np.tanh(C_hat @ x_next + H)
        b, c, a = np.linalg.norm(x_next - x), np.linalg.norm(x - x_prev), np.linalg.norm(x_next - x_prev)
        if b >= 1e-12 and c >= 1e-12:
            q2 = np.arccos(np.clip((b * b + c * c - a * a) / (2 * b * c), -1, 1))
        q1 = q_start[0] + OMEGA * t
        p = np.array([L1 * np.cos(q1) + L2 * np.cos(q1 + q2), L1 * np.sin(q1) + L2 * np.sin(q1 + q2)])
        errors.append((np.linalg.norm(p) - RADIUS) ** 2)
        if t >= T:
            best = min(best, np.mean(errors[-T:]))
    return best


# --------------------------------------------------------------------------- timing


def best_of(repeat, fn):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--quick", action="store_true", help="2,000 steps, one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--numpy-candidates", type=int, default=4)
    parser.add_argument("--numpy-steps", type=int, default=2_000)
    parser.add_argument("--chunk", type=int, default=FASTEST_CHUNK)
    parser.add_argument("--threads", type=int, default=0, help="numba threads (default: all cores)")
    args = parser.parse_args()
    if args.threads:
        numba.set_num_threads(args.threads)
    steps = 2_000 if args.quick else args.steps
    repeat = 1 if args.quick else args.repeat

    C0s = grid()
    K = C0s.shape[0]
    q_start = inverse_kinematics(*START)
    x0 = q_start / math.pi  # reach: θ = π y, so x0 = θ/π; the circle driver uses the same x0
    centre, half = np.zeros(2), np.full(2, math.pi)
    lane_steps = K * steps

    def engine_reach(C=C0s, s=steps, cycles=True, steps_out=None):
        return simd.reach_search(C, x0, DEP, s, JointRange(centre, half), ARM, TARGET, TOL,
                                 cycles=cycles, steps_out=steps_out)

    def engine_circle(C=C0s, s=steps, cycles=True, steps_out=None):
        return simd.circle_search(C, x0, DEP, s, q_start, OMEGA, ARM,
                                  AXIS_ORIGIN, AXIS_DIR, RADIUS, TOL, cycles=cycles, steps_out=steps_out)

    def chunked(run):
        return lambda: [run(C0s[i:i + args.chunk]) for i in range(0, K, args.chunk)]

    load_before = os.getloadavg()
    # Warm-up: compile (or load from the cache) every kernel timed below.
    engine_reach(C0s[:64], 200)
    engine_circle(C0s[:64], 200)
    scalar_reach(C0s[:4], x0, TAU, KAPPA, RHO, H, 200, TARGET, TOL)
    scalar_circle(C0s[:4], x0, TAU, KAPPA, RHO, H, 200, q_start, OMEGA, RADIUS, TOL)

    rows, needs = [], []
    for task, engine, scalar, numpy_loop in (
        ("reach", engine_reach,
         lambda: scalar_reach(C0s, x0, TAU, KAPPA, RHO, H, steps, TARGET, TOL),
         lambda C0: numpy_reach(C0, x0, args.numpy_steps)),
        ("circle", engine_circle,
         lambda: scalar_circle(C0s, x0, TAU, KAPPA, RHO, H, steps, q_start, OMEGA, RADIUS, TOL),
         lambda C0: numpy_circle(C0, x0, q_start, args.numpy_steps)),
    ):
        hit = engine()[0]
        assert np.all(hit == -1), "the worst case must not hit"
        t_engine = best_of(repeat, engine)
        t_chunks = best_of(repeat, chunked(engine))
        t_scalar = best_of(1, scalar)
        sample = C0s[:: K // args.numpy_candidates][: args.numpy_candidates]
        t_sample = best_of(1, lambda: [numpy_loop(C0) for C0 in sample])
        t_numpy = t_sample * (K / len(sample)) * (steps / args.numpy_steps)
        rows.append((task, "SIMD engine, one call", t_engine, t_engine))
        rows.append((task, f"SIMD engine, chunks of {args.chunk}", t_chunks, t_engine))
        needed = np.zeros(K, dtype=np.int64)
        engine(steps_out=needed)
        needs.append((task, needed.sum() / lane_steps, int(np.sum(needed == steps))))
        t_every = best_of(repeat, lambda: engine(cycles=False))
        rows.append((task, "SIMD engine, every step simulated (cycles=False)", t_every, t_engine))
        rows.append((task, "scalar numba prange, libm", t_scalar, t_engine))
        rows.append((task, f"numpy loop (extrapolated from {len(sample)}×{args.numpy_steps})", t_numpy, t_engine))
    cli_rows = cli_worst_case() if not args.quick else []
    load_after = os.getloadavg()

    print(f"{K} candidates × {steps:,} steps = {lane_steps:.3g} candidate-steps per task; "
          f"tol = {TOL:g} (no hits); start {START} m → θ = ({q_start[0]:.4f}, {q_start[1]:.4f}) rad")
    for task, fraction, never in needs:
        print(f"{task}: candidates are finished once their DEP state repeats exactly; the steps needed are "
              f"{100 * fraction:.1f} % of all ({never} candidates run all {steps:,} steps)")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numba threads = {numba.get_num_threads()}; "
          f"load average {load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print()
    print("| task | implementation | time [s] | candidate-steps/s | ns per candidate-step (wall) | × engine time |")
    print("|---|---|---:|---:|---:|---:|")
    for task, name, t, ref in rows:
        print(f"| {task} | {name} | {t:.3f} | {lane_steps / t:.3g} | {t / lane_steps * 1e9:.2f} | {t / ref:.1f} |")
    if cli_rows:
        print()
        print(f"The user-facing worst case, `dep-arm reach --start S --target={CLI_TARGET} --tolerance 1e-9 "
              "--no-record --json` (nothing is found; `elapsed_s` is the search: the kernel calls and the replay "
              "of the best candidate, not the one-off kernel load), and the same with `--objective robust`:")
        print()
        print("| start [m] | elapsed_s [s] | robust elapsed_s [s] | robust / plain | command wall [s] |")
        print("|---|---:|---:|---:|---:|")
        for start, plain, robust, wall in cli_rows:
            print(f"| {start} | {plain:.3f} | {robust:.3f} | {robust / plain:.2f} | {wall:.2f} |")


#: The CLI worst case (the robust-solutions issue): a target nothing reaches within 1e-9 m.
CLI_TARGET = "-0.2,0.7"
CLI_STARTS = ("0.6,0.3", "0.3,0.6", "-0.5,0.5", "0.7,-0.2", "0.2,-0.5")


def cli_worst_case(repeat: int = 2):
    """(start, elapsed_s, elapsed_s with --objective robust, command wall time) per start, best of ``repeat``."""
    import json
    import subprocess
    import sys

    rows = []
    for start in CLI_STARTS:
        best = {}
        for objective in ("first", "robust"):
            for _ in range(repeat):
                began = time.perf_counter()
                done = subprocess.run([sys.executable, "-m", "dep_arm_cli", "reach", "--start", start,
                                       f"--target={CLI_TARGET}", "--tolerance", "1e-9", "--no-record", "--json",
                                       "--objective", objective], capture_output=True, text=True)
                wall = time.perf_counter() - began
                out = json.loads(done.stdout)
                assert not out["found"], "the worst case must not hit"
                elapsed, walls = best.get(objective, (float("inf"), float("inf")))
                best[objective] = (min(elapsed, out["elapsed_s"]), min(walls, wall))
        rows.append((start, best["first"][0], best["robust"][0], best["first"][1]))
    return rows


if __name__ == "__main__":
    main()
