"""``tether-agents <command> [args]`` (or ``python -m agents <command>``): the agents' commands under
one name, each exactly ``python -m agents.<command>`` with the same arguments."""

from __future__ import annotations

import importlib
import sys

#: command -> (module, what it does); ``tether-agents train-select`` is ``python -m agents.train_select``
COMMANDS = {
    "evaluate": ("agents.evaluate", "evaluate policies on fixed seeds, one comparison table"),
    "train": ("agents.train", "train a PPO agent (stable-baselines3)"),
    "ceiling": ("agents.ceiling", "the per-seed ceiling: the best schedule with each seed's draw known"),
    "train-select": ("agents.train_select", "train the learned selector"),
    "single-schedule": ("agents.single_schedule", "the best single open-loop schedule of a dispersed benchmark"),
    "fit-scheduled": ("agents.fit_scheduled", "fit the drag-scheduled policy's table"),
    "optimize-open-loop": ("agents.optimize_open_loop", "optimise an open-loop schedule on the nominal benchmark"),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    rows = "\n".join(f"  {name:<{width}}  {what}" for name, (_, what) in COMMANDS.items())
    return f"usage: tether-agents <command> [args]  (--help after a command for its arguments)\n\ncommands:\n{rows}\n"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage(), end="")
        return 0
    name = argv[0].replace("_", "-")
    if name not in COMMANDS:
        print(f"tether-agents: unknown command {argv[0]!r}; expected one of {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
