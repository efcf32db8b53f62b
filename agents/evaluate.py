"""``python -m agents.evaluate``: evaluate policies on fixed seeds and print one comparison table.

The command; the code is :mod:`agents.evaluation.evaluate`."""

from agents.evaluation.evaluate import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
