"""Sweeps: many coverage maps, protocols or body runs, crossed over parameters, arms, starts and seeds, on Ray.

A sweep is a TOML spec (:mod:`.spec`) expanded into tasks with stable keys; each task is one pure
function call of its kind (:mod:`.tasks`, no Ray) that returns rows; the runner (:mod:`.runner`)
sends the tasks to Ray (local by default, a cluster with an address) and writes one Parquet part per
task, atomically, under ``DIR/parts/`` (:mod:`.store`), so a sweep resumes where it stopped. The
atlas (:mod:`.atlas`) is the ready sweep of coverage maps from every start cell of the paper's arm.

Ray and pyarrow are the ``dep_arm[distributed]`` extra, imported only where a sweep runs.
"""
