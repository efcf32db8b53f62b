"""A training curriculum over dispersion sets: which set each training episode draws from, by stage.

A config's ``curriculum`` (agents.training.ppo) is a list of stages, each ``{from_step: N, tiers: {set:
weight, ...}}``: from timestep N on, every new training episode draws its dispersions from one of the
named sets (:mod:`tether_env.dispersions`), picked with those weights. The first stage starts at 0;
the stages' steps increase. For example, nominal first and then Mars-GRAM-like profiles beside it::

    curriculum:
      - {from_step: 0, tiers: {nominal: 1.0}}
      - {from_step: 200000, tiers: {nominal: 0.5, gram: 0.5}}

Training episodes of ``gram`` fly the fitted Gauss-Markov model of the Mars-GRAM profiles (their
seeds are below the evaluation seeds), never the 200 profiles the evaluation flies.

The pick is asked by the environment at every lane reset (``Batch.tier_chooser``), from the
curriculum's own generator (seeded with the training seed), in the order the lanes reset, so a
training run is as deterministic as one without a curriculum. The stage is the one of the learner's
timestep count at the reset (agents.training.ppo updates it after every vector step: SB3 resets the
finished lanes inside the step, so a stage starts one vector step, n_envs timesteps, after its
``from_step``).
"""

from __future__ import annotations

import math

import numpy as np

from agents.common import finite, show


def parse(raw, where: str = "curriculum") -> list[tuple[int, dict[str, float]]] | None:
    """The stages of a config's ``curriculum`` (None: no curriculum), weights normalised; ValueError
    naming the field and the allowed values."""
    from tether_env import dispersions as disp

    if raw is None:
        return None
    if not isinstance(raw, list) or not raw:
        raise ValueError(f"{where}: expected a non-empty list of stages {{from_step: N, tiers: {{set: weight}}}}")
    stages = []
    for j, st in enumerate(raw):
        w = f"{where}[{j}]"
        if not isinstance(st, dict) or set(st) != {"from_step", "tiers"}:
            raise ValueError(f"{w}: expected exactly the keys from_step and tiers, got {show(st)}")
        t = st["from_step"]
        if isinstance(t, bool) or not isinstance(t, int) or t < 0:
            raise ValueError(f"{w}.from_step: {show(t)} must be an integer >= 0")
        if j == 0 and t != 0:
            raise ValueError(f"{w}.from_step: the first stage starts at 0, not {t}")
        if j > 0 and t <= stages[-1][0]:
            raise ValueError(f"{w}.from_step: {t} must be greater than the stage before's {stages[-1][0]}")
        tiers = st["tiers"]
        if not isinstance(tiers, dict) or not tiers:
            raise ValueError(f"{w}.tiers: expected a non-empty mapping of dispersion set -> weight")
        for name, wt in tiers.items():
            if name not in disp.names():
                raise ValueError(f"{w}.tiers: {show(name)} is not a dispersion set; allowed: {', '.join(disp.names())}")
            if isinstance(wt, bool) or not isinstance(wt, (int, float)) or not (finite(wt) and wt > 0):
                raise ValueError(f"{w}.tiers.{name}: {show(wt)} must be a finite number > 0")
        total = float(sum(tiers.values()))
        if not math.isfinite(total):
            raise ValueError(f"{w}.tiers: the weights {show(tiers)} overflow; give them as shares (e.g. 1 and 3)")
        stages.append((t, {name: float(wt) / total for name, wt in tiers.items()}))
    return stages


class Curriculum:
    """``Batch.tier_chooser`` for the stages of :func:`parse`; ``timesteps`` is set by the learner."""

    def __init__(self, stages, seed: int):
        if not stages:
            raise ValueError("curriculum: at least one stage is needed")
        self.stages = list(stages)
        # its own stream: picking draws nothing from the lanes' generators (but a lane's sets draw
        # different amounts from its stream, so its later draws follow the tiers it flew)
        self.rng = np.random.default_rng([int(seed), 0x7C])
        self.timesteps = 0
        self.counts: dict[str, int] = {}

    def weights_at(self, timesteps: int) -> dict[str, float]:
        """The tier weights of the stage in force at ``timesteps``."""
        return self.stages[self.stage_at(timesteps)][1]

    def stage_at(self, timesteps: int) -> int:
        """The index of the stage in force at ``timesteps`` (the first starts at 0)."""
        return max(j for j, (start, _) in enumerate(self.stages) if timesteps >= start)

    def __call__(self, lane: int) -> str:
        w = self.weights_at(self.timesteps)
        names = list(w)
        tier = names[0] if len(names) == 1 else names[int(self.rng.choice(len(names), p=list(w.values())))]
        self.counts[tier] = self.counts.get(tier, 0) + 1
        return tier
