"""The package type-checks clean with mypy, as configured in pyproject.toml ([tool.mypy]).

mypy and the stubs it needs come with the test extra.  Its cache goes to a
``.mypy_cache`` of the checkout (git-ignored): a first run takes some 15 s, later
ones a few seconds.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_mypy_is_clean():
    pytest.importorskip("mypy", reason="mypy is not installed (it comes with the test extra)")
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(ROOT / ".mypy_cache")],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_py_typed_ships():
    # PEP 561: without the marker, code importing agentsim is not checked against its types.
    assert (ROOT / "agentsim" / "py.typed").is_file()
