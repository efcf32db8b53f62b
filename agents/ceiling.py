"""``python -m agents.ceiling``: the benchmark's per-seed ceiling search.

The command; the code is :mod:`agents.evaluation.ceiling`."""

from agents.evaluation.ceiling import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
