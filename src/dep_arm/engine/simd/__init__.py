"""The fast search engine: DEP rollouts of many C0 candidates at once, in SIMD lanes.

Modules: :mod:`.lanes` (the state layout and the lane queues), :mod:`.stages` (a step's lane
loops), :mod:`.kinematics` (forward kinematics), :mod:`.reach` and :mod:`.circle` (the kernels
and their wrappers), :mod:`.inputs`.

:func:`reach_search` and :func:`circle_search` take the same arguments and return the same
results as the straightforward kernels of :mod:`dep_arm.engine.scalar`; the maths is the
contract of DESIGN.md §1-4 (``dep.dep_step``, ``drivers``), computed as below.

How it vectorises. Candidates go in blocks of :data:`LANES`; a block's state is one float64
array ``S[row, lane]`` (structure of arrays: a row per variable, a column per candidate). Each
step is a sequence of short *stage loops* ``for lane in range(LANES)`` (the step loop outside,
the lane loop inside, the same arithmetic in every lane), which LLVM turns into packed AVX2
(or AVX-512) code. What made that work, in numba 0.68:

* one 2-D state array whose row length is the compile-time constant ``LANES``, and row indices
  that are compile-time constants: the block is compiled once per n (``shape_n``, a tuple of n
  zeros, carries n in its type), so LLVM sees that rows never overlap and needs no run-time
  alias checks (separate arrays per variable, or rows at run-time offsets, either do not
  vectorise — "cannot identify array bounds" — or need checks in every loop);
* every helper compiled with ``forceinline=True`` (LLVM ``alwaysinline``) and not cached, so it
  is inlined into the block; numba's own ``inline="always"`` also works but made compilation
  5× slower, and a cached helper is linked as object code, which cannot be inlined;
* sin/cos/tanh from :mod:`fastmath` (branch-free, < 1 ulp), each run as 2-4 lane loops over its
  stages rather than one: on this Zen 2 a long loop body spills registers and waits on its own
  latency, and the split made tanh 1.5× faster;
* the hit step kept as a float row of ``S`` (an int array next to it blocked vectorisation).

``tests/test_simd.py`` checks the machine code for packed divisions, square roots and FMAs.

Lane queues. The candidates are split into one contiguous queue per thread (``prange``); a
block of :data:`LANES` lanes works through its queue, each lane with its own step count, and
every :data:`.lanes.REFILL_CHECK` steps (circle: every T) writes out the lanes whose candidate is
finished and loads the next candidates into them. Memory is O(n² + T) rows per block, never
O(steps). A candidate is finished at its hit, after ``steps``, or when its fate is sealed:

* Repeats. The DEP step map is deterministic and, after the C reset, does not depend on t; so
  once a lane's state (x_prev, x, x_next, C) equals an earlier one exactly, its future is the
  cycle between the two. Every :data:`.lanes.CYCLE_WINDOW` steps each lane's state is copied aside, and
  every step compared with that copy. On the paper's grid from (0.6, 0.3) m, 3,887 of the 4,096
  candidates repeat within 20,000 steps (314 fixed points, 2,932 of period 2, 607 of period 4,
  the longest 248), most by step 513, so the steps a search needs are 11 % of all its steps.
  Reach: the pose and the distance depend on the state only, so every later pose is one
  already tested: the candidate is finished, with the results of running every step. Circle:
  the error e_t depends on the state and on θ_0 = q_start_0 + ω t, but only through the tip's
  distance from the first joint's axis, which θ_0 does not change. The kernel therefore
  computes it from the tip in the first joint's axis frame, where θ_0 does not enter at all
  (not from the world position: there θ_0's rotation rounds differently at every step). Then
  e_t repeats with the state's period p, the ring of the last T errors from T steps later,
  and the running window sum (reset at every T-th step) once it has been re-summed: from
  there on it repeats with period lcm(p, T). So the candidate is finished 2T + lcm(p, T)
  steps after the first state of the repeat.
  ``cycles=False`` compares nothing and simulates every step; the tests check that the
  results are the same to the bit.

Rounding. The DEP arithmetic is the reference's (``dep.dep_step``), operation for operation,
with true divisions: the C update as ``C + (np.outer(dn, do) - C) / tau``; ‖C‖² summed left to
right in row-major order (``dep.frobenius``); ``Ĉ = kappa C / (‖C‖ + rho)`` elementwise;
y_i = tanh((Σ_j Ĉ_ij x_j, left to right) + h) with the shared :func:`fastmath.fast_tanh`.
Subnormal numbers are kept, as in the reference (a decayed candidate's C stalls at a few
multiples of 2^-1074, because C − C/tau rounds back to C; that costs ~8 % on such blocks).
DEP amplifies last-bit differences by 10^12 … 10^15 within the first ~200 steps of many
candidates (measured: numpy's tanh against libm's moves 6 of 12 random grid candidates by
4e-4 … 7e-2), so this exactness is what makes the engine agree with the reference on every
candidate's hit step; the tests check the DEP state bit for bit.

Forward kinematics. Each joint's axis is turned into z once, Rot(a, q) = Q Rz(q) Qᵀ with Q
orthonormal and Q e_z = a, and the constant matrices of neighbouring joints are merged, so a
joint costs a planar rotation and a 3×3 product per lane (with fused multiply-adds):
w ← B_j + G_j Rz(θ_j) w. This rounds differently from Rodrigues' formula (a few ulps of |p|).
Where G_j = I (every joint of a planar arm, flagged ``turn_only``), the product is skipped:
multiplying by its ones and zeros is exact, so the result is the same to the bit, at a third of
the cost. The FK's constants are read as scalars (a NumPy view per joint and step, such as
``G[j].ravel()``, cost as much as the arithmetic of a 64-lane block).

Tasks, evaluated exactly as the drivers define them:

* reach: hit at the first t >= 1 with |p_t − target| <= tol. The kernel compares |d|² with the
  largest double whose correctly rounded square root is <= tol, which is the same test, and
  keeps min |d|², whose square root is the min distance (sqrt is monotone).
* circle: θ_1 by the law of cosines, cos θ_1 = clip((b² + c² − a²)/(2bc), −1, 1) and
  sin θ_1 = √((1 − u)(1 + u)) (no arccos); θ_1 holds its value while b or c < 1e-12; θ_k>=2
  stay at q_start_k. e_t = (radial_t − radius)², radial_t = |(w_x, w_y)| for the tip w in the
  first joint's axis frame (θ_0 = q_start_0 + ω t turns w about that axis, which leaves the
  distance as it is; the world-frame computation of the reference rounds differently, by
  ~1e-16 m), and mse_t = (sum of the last T errors)/T. The sum is a running
  one (subtract the error leaving the window, add the new one; a ring of T rows per block),
  re-summed from scratch, oldest first, every T steps. Between re-sums it drifts by at most
  2(T − 1) roundings of the largest window sum since the last re-sum, |Δmse| <= 2Tε·max mse
  (ε = 2^-53; T = 100: 2.2e-14 max mse). The reference, ``np.mean`` of the window, sums
  pairwise; the two agree to that bound. Hit at the first t >= T with mse_t < tol, tested as
  "sum < the smallest double s with s/T >= tol" (the same test); best = (min sum)/T.

numba's cache does not track what a kernel inlines from other modules; :mod:`dep_arm.numerics.kernel_cache`
drops the cached kernels when any of their sources (this file, :mod:`fastmath`, …) changes.
"""

from dep_arm.engine.simd.circle import circle_search
from dep_arm.engine.simd.lanes import LANES
from dep_arm.engine.simd.reach import reach_search

__all__ = ["LANES", "circle_search", "reach_search"]
