"""The C0 search (paper §2.4, Fig. 3B): candidates in grid (or sampler) order through a compiled
engine, the first success verified by the reference rollout.

- :mod:`.grid`, :mod:`.samplers` — the paper's C0 grid and the random and Sobol samplers;
- :mod:`.options` — :class:`~.options.SearchOptions`, how a search runs, checked on construction;
- :mod:`.engines` — whether the engines are compiled, the tried candidates' paths (the engines by
  name and one kernel call are :mod:`dep_arm.engine.select`'s);
- :mod:`.search` — the checks a search makes before it runs (once: :func:`~.search.check_search`),
  and the search loop;
- :mod:`.result` — the frozen :class:`~.result.SearchResult` and the recorded candidate paths.
"""
