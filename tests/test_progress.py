"""Tests of agentsim.cli.progress: bars drawn only on a terminal, and cleared."""

from __future__ import annotations

import io

import pytest
from conftest import Terminal

from agentsim.cli.progress import Progress, ProgressBar, print_above
from agentsim.config.build import build_model
from agentsim.config.scenario import load_scenario
from agentsim.engines import simulate
from agentsim.sinks import Sinks


def test_progress_draws_the_iterations_on_a_terminal_and_clears_them(tiny):
    model = build_model(load_scenario(tiny))
    tty, quiet = Terminal(), io.StringIO()
    simulate(model, "des", Sinks([Progress(tty, every=0), Progress(quiet, every=0)]))
    assert quiet.getvalue() == ""
    drawn = tty.getvalue().split("\r")
    assert any(part.startswith("iterations:  50%") and " 15/30 " in part for part in drawn)
    assert any(" 30/30 " in part for part in drawn)
    assert drawn[-1] == "" and drawn[-2].strip() == ""  # the last thing drawn clears the line


def test_progress_bar_only_on_a_terminal():
    quiet = io.StringIO()
    bar = ProgressBar(quiet, every=0)
    bar(1, 4)
    bar(4, 4)
    assert quiet.getvalue() == ""
    tty = Terminal()
    bar = ProgressBar(tty, every=0)
    bar(1, 4)
    assert "runs:  25%" in tty.getvalue() and " 1/4 " in tty.getvalue()
    bar(4, 4)
    assert " 4/4 " in tty.getvalue()
    drawn = tty.getvalue().split("\r")
    assert drawn[-1] == "" and drawn[-2].strip() == ""  # the last thing drawn clears the line
    assert bar.bar is None


def test_progress_bar_is_cleared_when_the_runs_fail():
    tty = Terminal()
    with pytest.raises(RuntimeError), ProgressBar(tty, every=0) as bar:
        bar(1, 4)
        raise RuntimeError("a run failed")
    assert bar.bar is None and tty.getvalue().split("\r")[-2].strip() == ""


def test_a_closed_or_never_started_progress_closes_again_quietly():
    progress = Progress(Terminal(), every=0)
    progress.close()
    assert progress.bar is None and progress.stream.getvalue() == ""


def test_print_above_writes_the_line_on_any_stream():
    for stream in (io.StringIO(), Terminal()):
        print_above("agentsim: warning: x", stream)
        assert stream.getvalue() == "agentsim: warning: x\n"


def test_print_above_a_bar_redraws_the_bar_below_the_line():
    tty = Terminal()
    with ProgressBar(tty, every=0) as bar:
        bar(1, 4)
        print_above("a line", tty)
        before, line, after = tty.getvalue().partition("a line\n")
        assert line and " 1/4 " in before and " 1/4 " in after
