"""The C0 search (paper §2.4, Fig. 3B): candidates, reference rollouts, compiled kernels."""
