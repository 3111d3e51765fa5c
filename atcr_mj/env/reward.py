"""The environment's reward: funnel-normalised tracking error, a funnel-exit penalty and an
optional effort term; and the funnel figures of a recorded episode.

The step that ends at tick ``k`` earns, from the **true** position error
``e = p − p_d`` (what the harness's metrics grade, not the estimate the agent sees)::

    r_i = |e_i(t_k)| / (ε_i ρ_i(t_k)),   i ∈ {x, y}
    reward = − Σ_i min(r_i, c)²                      tracking, in [−2c², 0]
             − p · [max_i r_i ≥ 1]                    outside the funnel
             − w · Σ_j ((a_j − a'_j) / a_max,j)²      effort: the action's rate, normalised
                                                      by the spec's bound (a' = the last
                                                      action, 0 before the first)

with ``c = reward_clip`` (2), ``p = funnel_penalty`` (1) and ``w = effort_weight`` (0: off).
A step that ends in a fault (divergence) earns the worst tracking value ``−(2c² + p)`` and
ends the episode with discount 0. Only the position axes count: the paper's heading
funnel constrains ``θ − φ``, with ``φ`` a quantity inside its controller, which a learned
policy does not have.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..trace import Trace

Array = np.ndarray


@dataclass(frozen=True)
class Reward:
    """The reward above; ``scale`` is the action spec's bound ``a_max``."""

    clip: float
    penalty: float
    effort: float
    scale: Array

    @property
    def worst(self) -> float:
        """The reward of a faulted step."""
        return -(2.0 * self.clip**2 + self.penalty)

    def __call__(self, e_xy: Array, bound_xy: Array, action: Array, previous: Array) -> float:
        r = np.abs(e_xy) / bound_xy
        value = -float(np.sum(np.minimum(r, self.clip) ** 2))
        if np.max(r) >= 1.0:
            value -= self.penalty
        if self.effort > 0.0:
            value -= self.effort * float(np.sum(((action - previous) / self.scale) ** 2))
        return value


def funnel_stats(trace: Trace) -> dict[str, float]:
    """Share of the recorded ticks with the true position error inside the funnel on x and
    y, and the largest ``|e_i| / (ε_i ρ_i)`` over them (one run)."""
    r = np.abs(trace["e"][:, 0, :2]) / trace["bound"][:, 0, :2]
    return {"inside_share": float(np.mean(np.all(r < 1.0, axis=1))),
            "max_ratio": float(np.max(r))}
