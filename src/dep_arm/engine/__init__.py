"""The compiled engine: batched DEP rollouts of many C0 candidates, bit-identical to the reference.

- :mod:`simd` — the fast engine: candidates in SIMD lanes, one DEP step for every kernel
  (reach, circle, coverage), the kernels' forward kinematics;
- :mod:`scalar` and :mod:`scalar_coverage` — one candidate per thread, written as close to the
  reference stepper as compiled code allows: the cross-check of the fast engine.

Above the paper's rules (:mod:`dep_arm.dep`, :mod:`dep_arm.drivers`, :mod:`dep_arm.tasks`) and
the kinematics, below the search, coverage and robustness layers, which pick an engine by name.
Importing this package loads nothing; each kernel module compiles (or loads from cache) on import.
"""
