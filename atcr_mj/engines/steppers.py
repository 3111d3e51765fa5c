"""The two ways the physics plant steps ``N`` MuJoCo simulations, with one interface.

>>> import numpy as np
>>> from atcr_mj.engines.steppers import BatchStepper, DataStepper
>>> from atcr_mj.world.scene import build_scene
>>> scenes = [build_scene(), build_scene()]             # two simulations, one model each
>>> base, ids = scenes[0].info.base_body_id, np.arange(2)
>>> act = np.array(scenes[0].info.wheel_actuator_ids)
>>> ctrl = np.full((2, act.size), 0.5)                  # every wheel actuator's command
>>> states = []
>>> for st in (DataStepper(scenes, base), BatchStepper(scenes, base, nthread=2)):
...     st.set_ctrl(ids, act, ctrl)
...     assert st.step(ids, nstep=5) == {}              # {sim: MuJoCo's error} on failure
...     states.append(st.read())
>>> states[1]["qpos"].shape == (2, scenes[0].model.nq)
True
>>> all(np.array_equal(states[0][k], states[1][k]) for k in states[0])  # bit-identical
True

* :class:`DataStepper` — one ``MjData`` per simulation and ``mj_step`` (``--engine mujoco``;
  ``N = 1`` for a single run, or the "naive loop" of the benchmark);
* :class:`BatchStepper` — ``mujoco.batch.Batch`` with ``set_models``, stepping all
  simulations on a thread pool (``--engine batch``, sweeps). ``mujoco.batch`` is
  bit-identical to an ``mj_step`` loop, so both give the same trace.

``read()`` returns ``(N, …)`` arrays of ``sensordata, qpos, qvel, act, actuator_force``, the
base body's ``xpos``/``xmat``, all ``xpos``, the warning counters and ``time``. They are the
stepper's own buffers, refreshed in place by the next ``step``/``read`` (no copy, no
allocation per tick: views of the single ``MjData`` or of the batch's bound fields; stacked
once per read for ``N > 1`` ``MjData``): a caller copies what it keeps across a step. Where
``live`` is true they *are* the simulation's arrays, so a write to ``act`` is its state at the
next step; otherwise (``N > 1`` ``MjData``) ``set_act`` writes it. ``set_ctrl``'s columns
may be a slice (the wheels' consecutive actuators: no fancy-index assignment).
"""

from __future__ import annotations

import mujoco
import numpy as np

Array = np.ndarray


class DataStepper:
    """``N`` independent ``MjData``, stepped one after the other with ``mj_step``."""

    def __init__(self, scenes, base_body: int) -> None:
        self.models = [s.model for s in scenes]
        self.datas = [s.make_data() for s in scenes]
        self.base = base_body
        self.live = len(self.datas) == 1  # read() returns views of the one MjData
        self._ctrl = [d.ctrl for d in self.datas]  # live views, fetched once

    def set_ctrl(self, ids: Array, act: Array | slice, ctrl: Array) -> None:
        if self.live and len(ids) == 1:  # one MjData: one assignment of its (1, nu) view
            self._ctrl[0][None][:, act] = ctrl
            return
        for i, c in zip(ids, ctrl, strict=True):
            self._ctrl[i][act] = c

    def step(self, ids: Array, nstep: int) -> dict[int, str]:
        errors = {}
        for i in ids:
            try:
                mujoco.mj_step(self.models[i], self.datas[i], nstep=nstep)
            except mujoco.FatalError as exc:  # pragma: no cover - depends on MuJoCo
                errors[int(i)] = str(exc)
        return errors

    def read(self) -> dict[str, Array]:
        if not hasattr(self, "_out"):
            self._out, self._views = _data_buffers(self.datas, self.base)
        out, time = self._out, self._out["time"]
        for i, (x, v) in enumerate(zip(self.datas, self._views, strict=True)):
            time[i] = x.time
            for name, src in v:  # N > 1 (one MjData: none): its rows into the stacked buffers
                out[name][i] = src
        return out

    def set_friction(self, i: int, geoms: Array, mu: Array) -> None:
        self.models[i].geom_friction[geoms, 0] = mu

    def set_act(self, ids: Array, cols: Array, act: Array) -> None:
        for i, a in zip(ids, act, strict=True):
            self.datas[i].act[cols] = a


def _data_buffers(datas: list, base: int) -> tuple[dict[str, Array], list]:
    """``read()``'s buffers of ``N`` MjData: with one, views of its own arrays (``[None]``:
    the batch axis; ``time`` is a float, copied per read); with more, stacked ``(N, …)``
    arrays and, per MjData, the ``(name, source view)`` pairs a read copies."""
    def fields(x) -> dict[str, Array]:  # the MjData arrays are live views of its buffers
        return {"sensordata": x.sensordata, "qpos": x.qpos, "qvel": x.qvel, "act": x.act,
                "actuator_force": x.actuator_force, "base_xpos": x.xpos[base],
                "base_xmat": x.xmat[base], "xpos": x.xpos, "warnings": x.warning.number,
                "warning_info": x.warning.lastinfo}

    if len(datas) == 1:
        out = {k: v[None] for k, v in fields(datas[0]).items()}
        out["time"] = np.zeros(1)
        return out, [()]
    srcs = [fields(x) for x in datas]
    out = {k: np.empty((len(datas),) + v.shape) for k, v in srcs[0].items()}
    out["time"] = np.zeros(len(datas))
    return out, [tuple(s.items()) for s in srcs]


class BatchStepper:
    """All simulations in one ``mujoco.batch.Batch`` (one compiled model each)."""

    FIELDS = ("sensordata", "qpos", "qvel", "actuator_force", "xpos", "xmat", "time", "ctrl",
              "act")

    def __init__(self, scenes, base_body: int, nthread: int = 0) -> None:
        import mujoco.batch

        self.models = [s.model for s in scenes]
        self.batch = mujoco.batch.Batch(self.models[0], len(scenes), nthread=nthread)
        self.batch.set_models(self.models)
        # bind before stepping: a derived field bound later reads zero until the next call
        self.f = {name: self.batch.bind(name) for name in self.FIELDS}
        self.batch.reset()
        self.base = base_body
        self.live = True  # read() returns the bound fields themselves
        self._error = mujoco.batch.SimulationError

    def set_ctrl(self, ids: Array, act: Array | slice, ctrl: Array) -> None:
        c = self.f["ctrl"]
        if len(ids) == len(c):  # every simulation
            c[:, act] = ctrl
        elif isinstance(act, slice):
            c[np.asarray(ids), act] = ctrl
        else:
            c[np.ix_(ids, act)] = ctrl

    def step(self, ids: Array, nstep: int) -> dict[int, str]:
        if getattr(self, "_dirty", False):
            self.batch.set_models(self.models)
            self._dirty = False
        try:
            self.batch.step(ids=np.asarray(ids, dtype=np.int64), nstep=nstep)
        except self._error as exc:
            return {int(i): self.batch.error(int(i)) for i in exc.ids}
        return {}

    def read(self) -> dict[str, Array]:
        if not hasattr(self, "_out"):  # the bound fields are live views: built once
            f, warning = self.f, np.asarray(self.batch.warning)
            self._out = {
                "sensordata": f["sensordata"], "qpos": f["qpos"], "qvel": f["qvel"],
                "act": f["act"], "actuator_force": f["actuator_force"],
                "base_xpos": f["xpos"][:, self.base], "base_xmat": f["xmat"][:, self.base],
                "xpos": f["xpos"],
                "warnings": warning[..., 1], "warning_info": warning[..., 0], "time": f["time"],
            }
        return self._out

    def set_friction(self, i: int, geoms: Array, mu: Array) -> None:
        self.models[i].geom_friction[geoms, 0] = mu
        self._dirty = True  # the batch reads the models again (once) before the next step

    def set_act(self, ids: Array, cols: Array, act: Array) -> None:
        self.f["act"][np.ix_(ids, cols)] = act
