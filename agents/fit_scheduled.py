"""``python -m agents.fit_scheduled``: fit the drag-scheduled policy's table.

The command; the code is :mod:`agents.design.fit_scheduled`."""

from agents.design.fit_scheduled import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
