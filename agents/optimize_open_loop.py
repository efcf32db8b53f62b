"""``python -m agents.optimize_open_loop``: optimise the open-loop schedule on the nominal benchmark.

The command; the code is :mod:`agents.design.optimize_open_loop`."""

from agents.design.optimize_open_loop import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
