"""Policies that act through the environment's interface: ``action = policy(timestep)``.

* :class:`PaperPolicy` — the harness's own controller (the scenario's ``controller``:
  PPC by default, or SMC, PID) fed with the observation only: the estimated ``pose``, the
  world-frame reference entries, ``time`` and the observer's ``d_hat``/``d_hat_dot`` (the
  environment runs the scenario's ``observer``; without one they are zero). It computes
  what :func:`atcr_mj.engines.base.closed_loop` computes from the same numbers, so an
  episode reproduces ``atcr-mj run`` of the scenario bit for bit
  (``tests/test_env.py``). PPC+ESO, say, is ``make(name, observer="eso")``.
* :class:`RandomPolicy` — uniform actions over the action spec (seeded): the floor a
  learned controller has to beat.

:func:`rollout` runs one episode of any policy. Call a policy on every timestep, the
``LAST`` one included (its action is not used).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.controller import ControlOutput
from ..control.reference import RefSample
from ..errors import ConfigError
from ..factory import make_controller, make_funnel

Array = np.ndarray


class PaperPolicy:
    """The scenario's controller as a policy of ``env`` (made with ``action="vw"``)."""

    def __init__(self, env) -> None:
        task = env.task
        if task.actions.kind != "vw":
            raise ConfigError("action", f"PaperPolicy commands [v, omega], the environment "
                              f"takes {task.actions.kind!r}; allowed: 'vw'")
        cfg = task.config
        self.name = f"{cfg.controller}+{cfg.observer}"
        self.controller = make_controller(cfg, make_funnel(cfg))
        self.last: ControlOutput | None = None  # the controller's output of the last call

    def __call__(self, timestep) -> Array:
        obs = timestep.observation
        q = obs["pose"][None, :]
        if timestep.first():
            self.controller.reset(q)
        zero = np.zeros((1, 3))
        d_hat = obs["d_hat"][None, :] if "d_hat" in obs else zero
        d_hat_dot = obs["d_hat_dot"][None, :] if "d_hat_dot" in obs else zero
        ref = RefSample(obs["ref_position"][None, :], obs["ref_velocity"][None, :],
                        obs["ref_acceleration"][None, :])
        self.last = self.controller(float(obs["time"][0]), q, ref, d_hat, d_hat_dot)
        return self.last.u[0].copy()


class RandomPolicy:
    """Uniform random actions within ``env``'s action spec."""

    name = "random"

    def __init__(self, env, seed: int = 0) -> None:
        self.spec = env.action_spec()
        self.rng = np.random.default_rng(seed)

    def __call__(self, timestep) -> Array:
        return self.rng.uniform(self.spec.minimum, self.spec.maximum)


@dataclass(frozen=True)
class Episode:
    """One episode of :func:`rollout`: its return, steps, final discount and fault."""

    ret: float
    steps: int
    discount: float
    fault: str | None


def rollout(env, policy: Callable[[Any], Array]) -> Episode:
    """Run one episode of ``policy`` on ``env`` from a reset (the policy also sees ``LAST``)."""
    ts = env.reset()
    ret, steps = 0.0, 0
    while True:
        action = policy(ts)
        if ts.last():
            return Episode(ret, steps, float(ts.discount), env.task.fault)
        ts = env.step(action)
        ret += float(ts.reward)
        steps += 1
