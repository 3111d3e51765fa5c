"""dm_control's ``Physics`` over the harness's own simulation: one ``MjData``, not two.

:class:`HarnessPhysics` is a :class:`dm_control.mujoco.Physics` whose data *is* the physics
plant's ``MjData`` (wrapped, not copied), so ``physics.data``, ``physics.named``,
``physics.render`` and every dm_control utility see the very state the harness steps.

Why a subclass: ``rl.control.Environment`` advances an episode by ``physics.step(n)``,
``n`` physics steps with the control held. The harness's control period is more than
that — the floor friction schedule, ``h/dt`` steps with the wheel commands held, the
clamp of the drives' integrators, ``d_true`` of the period, the fault checks and, with
``observer_rate = physics``, the sensing model and observer at each sub-step — and
``atcr-mj run`` reproduces bit for bit only if the same code runs. So ``step(n)`` (``n =
h/dt``, which the environment passes) runs one period of the harness's period stepper,
:meth:`atcr_mj.engines.base.Loop.advance`; ``reset`` and ``after_reset`` leave the state
alone (the task's ``initialize_episode`` resets the plant, which builds its scene anew:
:meth:`rebind` then wraps the new data). MuJoCo's warnings are the harness's faults (an
episode end with discount 0), not dm_control's ``PhysicsError``, and, as in
:func:`atcr_mj.run.simulate`, MuJoCo's warning log is kept out of the working directory.
Read the state through the physics freely; writing it (``set_state``, ``named.data``)
bypasses the harness's sensing and records.
"""

from __future__ import annotations

from typing import Any

import mujoco as mj
from dm_control import mujoco
from dm_control.mujoco import wrapper

from ..engines.base import Loop
from ..engines.physics import PhysicsPlant
from ..engines.steppers import DataStepper
from ..outdir import mujoco_log

# Importing dm_control routes every MuJoCo warning of the process to absl logging; restore
# MuJoCo's own handler (stderr and MUJOCO_LOG.TXT, which a run sends to its folder:
# outdir.mujoco_log). Faults are read from ``mjData.warning`` either way.
mj.set_mju_user_warning(None)


class HarnessPhysics(mujoco.Physics):
    """The plant's ``MjData`` as a dm_control ``Physics``; ``step`` is one control period."""

    def __init__(self, loop: Loop, plant: PhysicsPlant, substeps: int) -> None:
        self._loop, self._plant, self._substeps = loop, plant, substeps
        super().__init__(self._plant_data())

    def _plant_data(self) -> Any:
        stepper = self._plant.stepper
        assert isinstance(stepper, DataStepper), "the environment steps one MjData"
        return wrapper.MjData(stepper.datas[0])

    def rebind(self) -> None:
        """Wrap the plant's new ``MjData`` after it was reset."""
        self._reload_from_data(self._plant_data())

    def step(self, nstep: int = 1) -> None:
        """One control period of the harness (``nstep`` must be its ``h/dt``)."""
        if nstep != self._substeps:
            raise ValueError(f"nstep: the harness steps whole control periods of "
                             f"{self._substeps} physics steps, got {nstep}")
        with mujoco_log(None):  # as simulate(): no MUJOCO_LOG.TXT in the working directory
            self._loop.advance()

    def reset(self, keyframe_id: int | None = None) -> None:
        """Nothing: the task's ``initialize_episode`` resets the plant (module docstring)."""

    def after_reset(self) -> None:
        """Nothing: the plant's fresh ``MjData`` has had its ``mj_forward``."""
