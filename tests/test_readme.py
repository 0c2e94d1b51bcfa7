"""The README is a front door that stays true: one page, its Python runs (twice, from elsewhere than
the repository), its printed answers are the ones it shows, and the README and docs/ link only to
what exists in the repository, in the project's own words."""

import ast
import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]
# The CI command, which CI reads from the README: it must stay there verbatim, in a bash block.
TEST_COMMAND = "pip install -e '.[test]' && ruff check . && lint-imports && python -m pytest -n auto --dist loadfile"
# A print whose line ends in "# → TEXT" must print exactly TEXT.
EXPECTED = re.compile(r"#\s*→\s*(?P<text>.+?)\s*$")


def fenced_blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```$", text, flags=re.DOTALL | re.MULTILINE)


def run_checking_printed_answers(source: str, namespace: dict) -> None:
    """Run ``source`` statement by statement; a ``print(...)`` on a line marked ``# → TEXT`` must
    print TEXT."""
    lines = source.splitlines()
    for statement in ast.parse(source).body:
        marked = EXPECTED.search(lines[statement.lineno - 1])
        if marked is None:
            exec(compile(ast.Module([statement], []), "README.md", "exec"), namespace)
            continue
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            exec(compile(ast.Module([statement], []), "README.md", "exec"), namespace)
        assert printed.getvalue().strip() == marked["text"], lines[statement.lineno - 1]


def test_the_readme_is_one_page():
    assert len(README.read_text().splitlines()) <= 300


def test_the_readme_keeps_the_test_command_verbatim_in_a_bash_block():
    assert any(TEST_COMMAND in block.splitlines() for block in fenced_blocks(README.read_text(), "bash"))


def test_the_readme_python_runs_twice_in_one_process_from_another_folder(tmp_path, monkeypatch):
    blocks = fenced_blocks(README.read_text(), "python")
    assert blocks, "the README has a Python example"
    assert all(len(block.strip().splitlines()) <= 10 for block in blocks)
    monkeypatch.chdir(tmp_path)
    for attempt in range(2):
        for block in blocks:
            run_checking_printed_answers(block, {"__name__": "__readme__"})
    # record=True wrote into recordings/ of the working directory, once per run
    assert len(list((tmp_path / "recordings").glob("reach-*.rrd"))) == 2


def test_the_printed_answer_check_fails_on_a_wrong_answer():
    with pytest.raises(AssertionError):
        run_checking_printed_answers("print(1 + 1)  # → 3\n", {})
    run_checking_printed_answers("x = 2\nprint(x, x + 1)  # → 2 3\n", {})


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_pages_are_in_the_project_s_own_words(page):
    text = page.read_text()
    for pattern in (r"DESIGN\.md", r"(?i)\bissues?\b", r"shared/", r"/work/", r"STYLE\.md", r"ECOSYSTEM\.md"):
        assert not re.search(pattern, text), (pattern, re.search(f".{{0,60}}{pattern}.{{0,60}}", text)[0])


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = re.sub(r"^```.*?^```$", "", page.read_text(), flags=re.DOTALL | re.MULTILINE)
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#+ (.+)$", text, flags=re.MULTILINE):
        base = slug(heading.replace("`", ""))
        count = seen.get(base, 0)
        seen[base] = count + 1
        out.add(base if count == 0 else f"{base}-{count}")
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_and_picture_points_at_a_file_or_heading_that_exists(page):
    text = re.sub(r"^```.*?^```$", "", page.read_text(), flags=re.DOTALL | re.MULTILINE)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"https?://", target):
            continue
        path, _, anchor = target.partition("#")
        where = (page.parent / path).resolve() if path else page
        assert where.exists(), f"{page.name}: {target} does not exist"
        assert ROOT in where.parents or where == ROOT, f"{page.name}: {target} is outside the repository"
        if anchor:
            assert anchor in anchors(where), f"{page.name}: no heading for #{anchor} in {where.name}"


def test_the_python_page_example_runs_from_another_folder(tmp_path, monkeypatch):
    (block,) = fenced_blocks((ROOT / "docs" / "python.md").read_text(), "python")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__python_md__"}
    run_checking_printed_answers(block, namespace)
    assert namespace["fastest"].found and namespace["circle"].recording.startswith(str(tmp_path.resolve()))
