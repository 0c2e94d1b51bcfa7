"""The C0 search (paper §2.4, Fig. 3B): candidates in grid (or sampler) order through a compiled
engine, the first success verified by the reference rollout.

- :mod:`.grid`, :mod:`.samplers` — the paper's C0 grid and the random and Sobol samplers;
- :mod:`.engines` — the engines by name, whether they are compiled, one kernel call;
- :mod:`.search` — the search loop and the checks it makes before it runs;
- :mod:`.result` — the frozen :class:`~.result.SearchResult` and the recorded candidate paths.
"""
