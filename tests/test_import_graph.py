"""The import graph of the library and the application has no cycle, at any level.

import-linter's layers contract keeps the named layers from importing upward and its independent
siblings (``|``) from importing each other; this test covers what a contract does not name: two
modules of one package importing each other, directly or round a longer loop. A cycle is looked for
among the modules, and among the children of every package (a module and a subpackage count as one
node each), so that ``a.x -> b.y -> a.z`` is a cycle of ``a`` and ``b``. Imports made only for type
checking (``if TYPE_CHECKING:``) do not count, as in pyproject's contracts.
"""

from __future__ import annotations

import grimp
import pytest

ROOTS = ("dep_arm", "dep_arm_cli")


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph(*ROOTS, exclude_type_checking_imports=True, cache_dir=None)


def _edges(graph, collapse) -> dict[str, set[str]]:
    """Importer -> imported, each module mapped by ``collapse`` (None: left out), without self loops."""
    edges: dict[str, set[str]] = {}
    for importer in graph.modules:
        a = collapse(importer)
        if a is None:
            continue
        for imported in graph.find_modules_directly_imported_by(importer):
            b = collapse(imported)
            if b is not None and b != a:
                edges.setdefault(a, set()).add(b)
    return edges


def find_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(node: str) -> None:  # the graph is a few hundred modules: recursion is shallow enough
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in edges.get(node, ()):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for node in sorted(set(edges) | {b for targets in edges.values() for b in targets}):
        if node not in index:
            visit(node)
    return out


def _child_of(package: str):
    prefix = package + "."

    def collapse(module: str) -> str | None:
        if not module.startswith(prefix):
            return None
        return prefix + module[len(prefix):].split(".")[0]

    return collapse


def test_the_cycle_finder_finds_a_cycle_and_only_cycles():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": {"c"}, "d": {"a", "c"}}) == []


def test_no_module_imports_itself_round_a_loop(graph):
    assert find_cycles(_edges(graph, lambda module: module)) == []


def test_no_two_children_of_a_package_import_each_other(graph):
    packages = sorted(m for m in graph.modules if graph.find_children(m))
    assert "dep_arm.engine" in packages and "dep_arm_cli" in packages
    cycles = {package: found for package in packages if (found := find_cycles(_edges(graph, _child_of(package))))}
    assert cycles == {}
