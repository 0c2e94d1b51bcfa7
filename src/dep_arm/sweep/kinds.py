"""The registry of a sweep's task kinds, and running a task: the one place that knows every kind."""

from __future__ import annotations

from dep_arm.sweep.body_task import BODY
from dep_arm.sweep.census_task import CENSUS
from dep_arm.sweep.tasks import CIRCLE_PROTOCOL, COVERAGE, REACH_PROTOCOL, Kind, Task

#: Every task kind by its spec name.
KINDS: dict[str, Kind] = {k.name: k for k in (COVERAGE, REACH_PROTOCOL, CIRCLE_PROTOCOL, BODY, CENSUS)}


def schema(kind: Kind):
    """The Arrow schema of a kind's parts: its :attr:`~Kind.task_columns` then its own columns."""
    import pyarrow as pa

    types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string(),
             "list<float64>": pa.list_(pa.float64()), "list<int64>": pa.list_(pa.int64()),
             "list<string>": pa.list_(pa.string())}
    return pa.schema([(name, types[t]) for name, t in {**kind.task_columns, **kind.columns}.items()])


def run_task(task: Task):
    """The rows of ``task`` as an Arrow table (the kind's :func:`schema`)."""
    import pyarrow as pa

    kind = KINDS[task.kind]
    return pa.Table.from_pydict(kind.run({**task.fields, "key": task.key}), schema=schema(kind))


def run_tasks_here(tasks) -> object:
    """Every task in this process, in order, as one table: the reference a sweep must equal."""
    import pyarrow as pa

    return pa.concat_tables([run_task(t) for t in tasks])
