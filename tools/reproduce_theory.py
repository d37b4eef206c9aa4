"""Print (or write) the Section III part of REPRODUCTION.md: the paper's bounds against runs.

Usage::

    .venv/bin/python tools/reproduce_theory.py                  # print the section
    .venv/bin/python tools/reproduce_theory.py --out FILE       # write it to FILE
    .venv/bin/python tools/reproduce_theory.py --out FILE --check   # exit 1 if FILE differs

The section is :func:`agentsim.reproduce.theory.section`; ``tools/reproduce_paper.py``
puts it at the end of the whole report.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from agentsim import reproduce
from agentsim.reproduce import theory

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def render() -> str:
    """The Section III lines, one per line, from the scenarios beside this tool."""
    return "\n".join(theory.section(SCENARIOS)) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if --out is stale")
    parser.add_argument("--out", type=Path, help="write the section here (default: print it)")
    args = parser.parse_args(argv)
    if args.out is None:
        if args.check:
            parser.error("--check needs --out FILE")
        print(render(), end="")
        return 0
    return reproduce.write_or_check(render(), args.out, args.check, "tools/reproduce_theory.py")


if __name__ == "__main__":
    sys.exit(main())
