"""The shape shared by the identify-and-select policies (:mod:`agents.policies.npc_select`,
:mod:`agents.policies.learned_select`): hold the reel and record the measurements until the pick, then fly
the member picked from that record, or hand over to a fallback policy when the pick is not trusted.

The fallback (an npc policy) sees every measurement from the start, since its observer needs them,
and is told the hold actually sent (its ``cmd``), so that it can take over at the pick as if it had
flown alone (bit for bit, where it would itself have held until then: npc_v1 does)."""

from __future__ import annotations

import copy

import numpy as np

from tether_env.policies import Policy


class HoldThenPick(Policy):
    """Subclasses set ``pick_time_s``, ``record_keys`` and ``fallback`` (a rate policy or None), call
    :meth:`reset_hold` from ``reset``, and define :meth:`pick` (the record -> a member index, or
    None: not trusted, the fallback flies; None is returned only when there is a fallback) and
    :meth:`member_command` (the picked member's command at t)."""

    mode = "rate"

    def reset_hold(self, scenario) -> None:
        self.history: list[list[float]] = []
        self.member = -1
        self.fallback_active = False
        self._fb = None
        if self.fallback is not None:
            self._fb = copy.deepcopy(self.fallback)
            self._fb.reset(scenario)

    def pick(self, record: np.ndarray) -> int | None:
        raise NotImplementedError

    def member_command(self, t: float) -> float:
        raise NotImplementedError

    def command(self, m: dict) -> float:
        t = m["t_s"]
        if self.fallback_active:
            return self._fb.command(m)
        fb_cmd = None
        if self._fb is not None and self.member < 0:
            fb_cmd = self._fb.command(m)
            if hasattr(self._fb, "cmd"):
                self._fb.cmd = 0.0
        if self.member < 0:
            if t > 0.0:
                self.history.append([m[k] for k in self.record_keys])
            if t < self.pick_time_s - 1e-6:
                return 0.0
            pick = self.pick(np.asarray(self.history, dtype=float))
            if pick is None:
                self.fallback_active = True
                if hasattr(self._fb, "cmd"):
                    self._fb.cmd = fb_cmd
                return fb_cmd
            self.member = pick
        return self.member_command(t)
