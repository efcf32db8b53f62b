"""The policy registry: one name space for ``python -m agents.evaluate --policy`` and
``tether-aerocapture simulate --policy`` (:func:`tether_env.policies.from_spec` asks here for the
names it does not know itself).

Names::

    passive               the paper's baseline: the reel holds
    rate:<m/s>, tension:<N>   constant commands (tether_env.policies)
    schedule:<file.yaml>  a piecewise-linear schedule (tether_env.policies.Schedule)
    open-loop-optimized   configs/policies/open_loop_optimized.yaml (python -m agents.optimize_open_loop)
    tension-setpoint      closed-loop tension law (mode "tension"), agents.policies.ppo.TensionSetpoint
    npc                   numerical predictor-corrector on the dumbbell (agents.policies.npc.NPC), v0's parameters
    npc:<file.yaml>       the same with the parameters of a file (configs/policies/npc_v1.yaml: benchmark v1)
    scheduled:<file.yaml> drag-scheduled schedule selection (agents.policies.scheduled.DragScheduled;
                          configs/policies/scheduled_v1.yaml: benchmark v1)
    ppo:<run dir or model.zip>   a trained stable-baselines3 agent (agents.policies.ppo.PPOPolicy); a bare
                          name or agents/pretrained/<name> is looked up among the shipped agents
    select:<run dir>      the learned selector (agents.policies.learned_select.LearnedSelect, trained by
                          agents.training.select); looked up among the shipped agents as ppo: is
"""

from __future__ import annotations

from pathlib import Path

from agents.common import OPEN_LOOP_OPTIMIZED, PRETRAINED, find
from agents.policies.learned_select import MODEL_FILE as SELECT_MODEL_FILE
from agents.policies.learned_select import LearnedSelect
from agents.policies.npc import NPC
from agents.policies.ppo import PPOPolicy, TensionSetpoint
from agents.policies.scheduled import DragScheduled
from tether_env.policies import Passive, Policy, Schedule

#: the names this registry adds to tether_env.policies' own (passive, rate:, tension:, schedule:)
NAMES = ("open-loop-optimized", "tension-setpoint", "npc", "npc:<file.yaml>", "scheduled:<file.yaml>", "ppo:<run dir>",
         "select:<run dir>")
#: the model files a run directory of agents.training.ppo holds (PPOPolicy flies best_model.zip, else model.zip)
PPO_MODEL_FILES = ("best_model.zip", "model.zip")
_EXPECTED = ("expected passive, rate:<m/s>, tension:<N>, schedule:<file.yaml>, open-loop-optimized, "
             "tension-setpoint, npc, npc:<file.yaml>, scheduled:<file.yaml>, ppo:<run dir> or select:<run dir>")


def _spec_path(arg: str) -> Path:
    """A spec's file or folder: the path as given (from the current folder), else a shipped name
    (``configs/...``, ``agents/pretrained/...``: :func:`agents.common.find`, in an installed wheel
    too), else a shipped agent by its bare name (``ppo_rate_lumped``); the path as given when none
    exists (the loader then says so)."""
    found = find(arg)
    if found is None and arg and (PRETRAINED / arg).exists():
        found = PRETRAINED / arg
    return found if found is not None else Path(arg)


def _check_ppo_run(text: str, arg: str) -> Path:
    """The file or folder of a ``ppo:`` spec, checked without loading the agent: ValueError for a
    missing path, a folder without ``config.yaml`` or a model, and a learned selector's run (whose
    folder also holds a ``config.yaml``: ``select:`` flies it)."""
    path = _spec_path(arg)
    if not arg or not path.exists():
        also = "" if not arg or Path(arg).is_absolute() else f", nor {PRETRAINED / arg}"
        raise ValueError(f"--policy {text!r}: the run directory or model file {arg!r} does not exist{also}")
    run = path if path.is_dir() else path.parent
    if (run / SELECT_MODEL_FILE).is_file() and not any((run / m).is_file() for m in PPO_MODEL_FILES):
        raise ValueError(f"--policy {text!r}: {run} is a run of agents.training.select (it holds "
                         f"{SELECT_MODEL_FILE}, no model.zip); fly it as select:{arg}")
    if not (run / "config.yaml").is_file():
        raise ValueError(f"--policy {text!r}: {run} has no config.yaml; expected a run directory of agents.training.ppo")
    if path.is_dir() and not any((run / m).is_file() for m in PPO_MODEL_FILES):
        raise ValueError(f"--policy {text!r}: {run} holds no {' or '.join(PPO_MODEL_FILES)}; expected a run "
                         "directory of agents.training.ppo")
    return path


def _check_select_run(text: str, arg: str) -> Path:
    """The folder of a ``select:`` spec, checked for existence (ValueError naming the spec)."""
    path = _spec_path(arg)
    if not arg or not path.exists():
        also = "" if not arg or Path(arg).is_absolute() else f", nor {PRETRAINED / arg}"
        raise ValueError(f"--policy {text!r}: the run directory {arg!r} does not exist{also}")
    run = path if path.is_dir() else path.parent
    if not (run / SELECT_MODEL_FILE).is_file() and any((run / m).is_file() for m in PPO_MODEL_FILES):
        raise ValueError(f"--policy {text!r}: {run} is a run of agents.training.ppo (it holds a model.zip, no "
                         f"{SELECT_MODEL_FILE}); fly it as ppo:{arg}")
    return path


def check_policy_spec(name: str) -> None:
    """Check a policy name without building the policy (no model is loaded): ValueError with a
    message for an unknown name, a missing schedule file, a missing or mistaken run directory
    (a selector's run named as ``ppo:``, a PPO run as ``select:``) or a bad constant command."""
    text = str(name).strip()
    if text in ("passive", "open-loop-optimized", "open_loop_optimized", "tension-setpoint", "npc"):
        return
    if text.partition(":")[0] in ("rate", "tension"):  # tether_env.policies' own constant commands
        from tether_env.policies import from_spec

        from_spec(text)
        return
    if text.startswith("schedule:"):
        Schedule.from_file(_spec_path(text.partition(":")[2]))
        return
    if text.startswith("npc:"):
        NPC.from_file(_spec_path(text.partition(":")[2]))
        return
    if text.startswith("scheduled:"):
        DragScheduled.from_file(_spec_path(text.partition(":")[2]))
        return
    if text.startswith("select:"):
        LearnedSelect.from_run(_check_select_run(text, text.partition(":")[2]))
        return
    if text.startswith("ppo:"):
        _check_ppo_run(text, text.partition(":")[2])
        return
    raise ValueError(f"--policy {text!r}: {_EXPECTED}")


def make_policy(name: str) -> Policy:
    """A policy from its name (module docstring)."""
    text = str(name).strip()
    if text == "passive":
        return Passive()
    if text in ("open-loop-optimized", "open_loop_optimized"):
        pol = Schedule.from_file(OPEN_LOOP_OPTIMIZED)
        pol.name = "open-loop-optimized"
        return pol
    if text.startswith("schedule:"):
        return Schedule.from_file(_spec_path(text.partition(":")[2]))
    if text == "tension-setpoint":
        return TensionSetpoint()
    if text == "npc":
        return NPC()
    if text.startswith("npc:"):
        return NPC.from_file(_spec_path(text.partition(":")[2]))
    if text.startswith("scheduled:"):
        return DragScheduled.from_file(_spec_path(text.partition(":")[2]))
    if text.startswith("ppo:"):
        return PPOPolicy(_check_ppo_run(text, text.partition(":")[2]))
    if text.startswith("select:"):
        return LearnedSelect.from_run(_check_select_run(text, text.partition(":")[2]))
    if text.partition(":")[0] in ("rate", "tension"):  # the names tether_env.policies shares
        from tether_env.policies import from_spec

        return from_spec(text)
    raise ValueError(f"--policy {text!r}: {_EXPECTED}")


