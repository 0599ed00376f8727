"""The README and docs/ tell the truth: their Python snippets run and print the values their
comments show, their figures exist, their links lead somewhere, the README's figure was drawn
by the code as it is now (docs/figures.json), the README stays a newcomer's page (<= 300
lines), and every "docs/conventions.md, reading N" the code cites is in docs/conventions.md."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest
from conftest import load_script

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
#: The pages a reader follows from the README: the README itself, then docs/*.md.
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PAGE_IDS = [page.relative_to(ROOT).as_posix() for page in PAGES]
SNIPPET = re.compile(r"```python\n(.*?)```", flags=re.DOTALL)
SNIPPETS = SNIPPET.findall(README)
#: The pages with Python snippets (the README first).
WITH_SNIPPETS = [page for page in PAGES if SNIPPET.search(page.read_text(encoding="utf-8"))]
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


def _text(page: Path) -> str:
    return page.read_text(encoding="utf-8")


def _expected_outputs(code: str) -> list[str]:
    """The comment of every line that prints, in order (each print writes one line)."""
    return [line.split("#", 1)[1].strip() for line in code.splitlines()
            if line.lstrip().startswith("print(") and "#" in line]


def _anchors(text: str) -> set[str]:
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces to -."""
    anchors = set()
    for heading in re.findall(r"^#{1,6} +(.+?) *$", text, flags=re.MULTILINE):
        slug = re.sub(r"[^\w\- ]", "", heading.lower().replace("`", ""))
        anchors.add(slug.replace(" ", "-"))
    return anchors


def test_the_readme_has_its_snippets():
    assert len(SNIPPETS) >= 2
    assert all(_expected_outputs(code) for code in SNIPPETS)


def test_the_readme_is_a_newcomers_page():
    lines = README.splitlines()
    assert len(lines) <= 300, f"README.md has {len(lines)} lines: move reference material to docs/"
    for heading in ("## Two commands", "## Python API in ten lines", "## Command line",
                    "## Design", "## Where to read more"):
        assert heading in lines, heading
    design = README.split("## Design", 1)[1].split("\n## ", 1)[0]
    assert "```\nmobman_pin/" in design and "controllers/" in design  # the package map's tree


@pytest.mark.parametrize("page", WITH_SNIPPETS, ids=[p.relative_to(ROOT).as_posix()
                                                     for p in WITH_SNIPPETS])
def test_snippets_print_what_their_comments_say(page, tmp_path, monkeypatch):
    """Run every snippet of a page in one namespace (as a reader pasting them in order); each
    printed number matches the comment's to its 3 significant digits."""
    snippets = SNIPPET.findall(_text(page))
    monkeypatch.chdir(tmp_path)  # the snippets may save runs
    namespace: dict = {}
    for k, code in enumerate(snippets):
        where = f"{page.name} snippet {k + 1}"
        expected = _expected_outputs(code)
        assert expected, f"{where} prints nothing its comments show"
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, where, "exec"), namespace)
        printed = out.getvalue().splitlines()
        assert len(printed) == len(expected), (where, printed)
        for got, comment in zip(printed, expected):
            got_numbers = [float(x) for x in NUMBER.findall(got)]
            want = [float(x) for x in NUMBER.findall(comment)][:len(got_numbers)]
            assert len(want) == len(got_numbers), f"{where}: {got!r} vs # {comment}"
            for g, w in zip(got_numbers, want):
                assert g == pytest.approx(w, rel=5e-3), f"{where}: {got!r} vs # {comment}"


@pytest.mark.parametrize("page", PAGES, ids=PAGE_IDS)
def test_images_exist(page):
    for path in IMAGE.findall(_text(page)):
        assert (page.parent / path).is_file(), f"{page.name}: {path}"


@pytest.mark.parametrize("page", PAGES, ids=PAGE_IDS)
def test_links_lead_to_files_and_headings_that_exist(page):
    for target in LINK.findall(_text(page)):
        if re.match(r"[a-z]+:", target):  # http(s), mailto: not checked offline
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path) if path else page
        assert file.exists(), f"{page.name}: {target} (no such file)"
        if anchor and file.suffix == ".md":
            assert anchor in _anchors(_text(file)), f"{page.name}: {target} (no such heading)"


def test_the_readme_links_every_page_of_docs():
    for page in PAGES[1:]:
        assert f"(docs/{page.name}" in README, f"docs/{page.name} is not linked from the README"


def test_every_reading_the_code_cites_is_in_the_conventions():
    readings = set(re.findall(r"^\*\*Reading (\d+) ", _text(ROOT / "docs" / "conventions.md"),
                              flags=re.MULTILINE))
    assert readings == {str(n) for n in range(1, len(readings) + 1)}  # numbered 1..N, none lost
    cited = {}
    for folder in ("mobman_pin", "controllers", "tests", "scripts"):
        for source in (ROOT / folder).rglob("*.py"):
            if source == Path(__file__).resolve():
                continue  # this test names the old file to refuse it
            text = source.read_text(encoding="utf-8")
            assert "READING-NOTES" not in text, f"{source}: cite docs/conventions.md instead"
            for number in re.findall(r"docs/conventions\.md, reading (\d+)", text):
                cited.setdefault(number, source)
    assert cited, "no docstring cites docs/conventions.md"
    for number, source in cited.items():
        assert number in readings, f"{source} cites reading {number}, not in docs/conventions.md"


@pytest.mark.parametrize("name, kind", [("my_robot.toml", "parameter file"),
                                        ("my_robot_description.toml", "robot description")])
def test_both_robot_file_formats_have_an_example_that_loads(name, kind, capsys):
    """The README's "A robot of your own": a parameter file and a robot description, each an
    example whose header says it is one and which command loads it, and `mobman info --robot
    FILE` loads both (each recognised by its keys)."""
    from mobman_pin.cli import main

    path = ROOT / "examples" / name
    header = "".join(line for line in _text(path).splitlines(keepends=True)
                     if line.startswith("#"))
    assert kind in header and f"mobman info --robot examples/{name}" in header, name
    assert f"examples/{name}" in README, f"the README does not point to examples/{name}"
    assert main(["info", "--robot", str(path)]) == 0
    assert "self-check: passed" in capsys.readouterr().out


def test_readme_figures_are_not_older_than_the_code_that_draws_them():
    inputs = load_script("figure_inputs")
    records = inputs.load()
    for figure in inputs.INPUTS:
        assert figure in records, f"{figure}: no fingerprint; run its script in scripts/"
        stored = records[figure]
        now = inputs.fingerprint(figure, stored["settings"])
        assert stored["inputs_sha256"] == now, (
            f"{figure} is older than the code that draws it (changed since: "
            f"{', '.join(inputs.changed(figure)) or 'the settings'}): regenerate it "
            f"(python scripts/make_readme_figure.py) and commit it with docs/figures.json")


def test_the_fingerprint_sees_code_but_not_docstrings(tmp_path, monkeypatch):
    inputs = load_script("figure_inputs")
    source = tmp_path / "m.py"
    monkeypatch.setattr(inputs, "ROOT", tmp_path)
    monkeypatch.setitem(inputs.INPUTS, "fig.png", ("*.py",))
    source.write_text('"""Doc."""\nX = 1  # a comment\n')
    first = inputs.fingerprint("fig.png", {"duration": 40.0})
    source.write_text('"""Another doc."""\nX = 1\n')
    assert inputs.fingerprint("fig.png", {"duration": 40.0}) == first
    assert inputs.fingerprint("fig.png", {"duration": 20.0}) != first
    source.write_text('"""Doc."""\nX = 2\n')
    assert inputs.fingerprint("fig.png", {"duration": 40.0}) != first
