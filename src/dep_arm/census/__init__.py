"""A census of short-circuit DEP's attractors in n dimensions (the paper's closing question: "does
DEP scale? What are the limit cycles of higher dimensional DEP systems?"); docs/census.md.

- :mod:`kernel` — DEP of any n with its tangent map, compiled, bit for bit the reference stepper;
- :mod:`tangent` — the tangent map's readable reference; :mod:`lyapunov` — the largest Lyapunov
  exponent by tangent dynamics and when an estimate counts;
- :mod:`classify` — the classifier (zero, fixed, periodic, quasi-periodic, chaotic, undecided);
- :mod:`draws` — the random batches of x0 and C0; :mod:`run` — a batch, one row per run;
- :mod:`report` — the census's tables and figures from a sweep's parts.

Nothing is imported here: the kernel loads numba, the report matplotlib and pyarrow.
"""
