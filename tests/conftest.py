"""Helpers shared by the command-line tests."""

from __future__ import annotations


def one_line_error(capsys, *fragments: str) -> str:
    """Assert stderr is one ``agentsim: error: ...`` line holding every fragment; return it."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("agentsim: error: "), err
    for fragment in fragments:
        assert fragment in err, err
    return err
