"""``python -m agents.single_schedule``: the best single open-loop schedule of a dispersed benchmark.

The command; the code is :mod:`agents.design.single_schedule`."""

from agents.design.single_schedule import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
