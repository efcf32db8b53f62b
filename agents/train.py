"""``python -m agents.train``: train a PPO agent on the native vector environment.

The command; the code is :mod:`agents.training.ppo`."""

from agents.training.ppo import build_parser, main

__all__ = ["build_parser", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
