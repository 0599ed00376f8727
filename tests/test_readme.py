"""The README tells the truth: its Python snippets run and print the values their comments
show, its figures exist and were drawn by the code as it is now (docs/figures.json)."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
SNIPPETS = re.findall(r"```python\n(.*?)```", README, flags=re.DOTALL)
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _figure_inputs():
    spec = importlib.util.spec_from_file_location("figure_inputs",
                                                  ROOT / "scripts" / "figure_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _expected_outputs(code: str) -> list[str]:
    """The comment of every line that prints, in order (each print writes one line)."""
    return [line.split("#", 1)[1].strip() for line in code.splitlines()
            if line.lstrip().startswith("print(") and "#" in line]


def test_the_readme_has_its_snippets():
    assert len(SNIPPETS) >= 2
    assert all(_expected_outputs(code) for code in SNIPPETS)


def test_readme_snippets_print_what_their_comments_say(tmp_path, monkeypatch):
    """Run every snippet in one namespace (as a reader pasting them in order); each printed
    number matches the comment's to its 3 significant digits."""
    monkeypatch.chdir(tmp_path)  # the snippets may save runs
    namespace: dict = {}
    for k, code in enumerate(SNIPPETS):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"README snippet {k + 1}", "exec"), namespace)
        printed = out.getvalue().splitlines()
        expected = _expected_outputs(code)
        assert len(printed) == len(expected), (k, printed)
        for got, comment in zip(printed, expected):
            got_numbers = [float(x) for x in NUMBER.findall(got)]
            want = [float(x) for x in NUMBER.findall(comment)][:len(got_numbers)]
            assert len(want) == len(got_numbers), f"snippet {k + 1}: {got!r} vs # {comment}"
            for g, w in zip(got_numbers, want):
                assert g == pytest.approx(w, rel=5e-3), f"snippet {k + 1}: {got!r} vs # {comment}"


def test_readme_images_exist():
    for path in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README):
        assert (ROOT / path).is_file(), path


def test_readme_figures_are_not_older_than_the_code_that_draws_them():
    inputs = _figure_inputs()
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
    inputs = _figure_inputs()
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
