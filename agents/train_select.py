"""``python -m agents.train_select``: train the learned selector.

The command; the code is :mod:`agents.training.select`."""

from agents.training.select import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
