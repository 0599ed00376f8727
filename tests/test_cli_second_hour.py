"""The ``mobman`` command in a newcomer's second hour: run folders that never replace each
other, exit codes that tell failures apart, messages that name what to type, help that says
each default once."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from mobman_pin import cli

ROOT = Path(__file__).resolve().parents[1]


def _subparsers() -> dict:
    parser = cli.build_parser()
    return {"mobman": parser,
            **next(a for a in parser._actions if a.dest == "command").choices}


def test_help_says_each_default_once():
    for name, parser in _subparsers().items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            if not action.help:
                continue
            text = formatter._expand_help(action)
            said = re.findall(r"\bdefault\b", text, re.IGNORECASE)
            assert len(said) <= 1, f"mobman {name} {'/'.join(action.option_strings)}: {text}"


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(),
                    reason="not a git checkout")
def test_the_api_reference_folder_is_ignored_by_git():
    status = subprocess.run(["git", "check-ignore", "-q", "docs/api/index.html"], cwd=ROOT)
    assert status.returncode == 0
