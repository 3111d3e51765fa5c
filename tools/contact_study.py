"""Why the measured effective track χ(μ) departs from the rigid Coulomb 1.62: one factor at a
time on the open-loop spin test of ``atcr-mj calibrate`` (robot alone, ideal track, command
v = 0.3 m/s, ω = 1 rad/s). Prints the yaw-rate ratio (achieved / commanded ω; Coulomb: 0.616)
at μ 0.2 / 0.5 / 0.8 and the wheel-speed standard deviation at μ 0.8 (rad/s).

    python tools/contact_study.py

Factors: MuJoCo's friction impedance ratio (``impratio``), noslip iterations (which remove
the regularised creep), harder contacts (``solimp``), the wheel's rotor inertia (armature) and
the time step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from atcr_mj.control.mapper import WheelMapper
from atcr_mj.world.floor import FloorConfig
from atcr_mj.world.robot import RobotConfig
from atcr_mj.world.scene import build_scene
from atcr_mj.world.trolleys import TrolleyConfig

CASES = {
    "as built": {},
    "impratio 100": {"impratio": 100},
    "noslip 10 iterations": {"noslip": 10},
    "solimp 0.99-0.999": {"solimp": [0.99, 0.999, 0.001, 0.5, 2]},
    "armature 0.5 kg m^2": {"armature": 0.5},
    "dt 1 ms": {"dt": 0.001},
    "dt 0.5 ms": {"dt": 0.0005},
    "dt 0.25 ms": {"dt": 0.00025},
}


def spin(mu: float, impratio: float = 10, noslip: int = 0, solimp=None, armature=None,
         dt: float | None = None, seconds: float = 4.0, settle: float = 1.5):
    """Yaw-rate ratio and wheel-speed std of the open-loop ideal-track command."""
    scene = build_scene(RobotConfig(), TrolleyConfig(), FloorConfig(mu=mu), 0, (0, 0, 0))
    m, info = scene.model, scene.info
    m.opt.impratio, m.opt.noslip_iterations = impratio, noslip
    if dt:
        m.opt.timestep = dt
    for g in info.floor_geom_ids:
        if solimp is not None:
            m.geom_solimp[g] = solimp
    if armature is not None:
        m.dof_armature[np.asarray(info.wheel_dof_adrs)] = armature
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    mapper = WheelMapper(info.wheel_radius, info.track, 1.0, 1e9, 1e9, m.opt.timestep)
    mapper.reset(1)
    wheel, *_ = mapper(np.array([[0.3, 1.0]]))
    d.ctrl[np.asarray(info.wheel_actuator_ids)] = wheel[0]
    yaw, ws = [], []
    for k in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
        if k * m.opt.timestep >= settle:
            yaw.append(d.qvel[info.base_dof_adr + 5])
            ws.append(d.qvel[np.asarray(info.wheel_dof_adrs)].copy())
    return float(np.mean(yaw)) / 1.0, float(np.std(np.array(ws), axis=0).mean())


def main() -> None:
    print("| case | yaw-rate ratio μ 0.2 / 0.5 / 0.8 | wheel-speed std at μ 0.8 (rad/s) |")
    print("|---|---|---|")
    for name, kw in CASES.items():
        r = [spin(mu, **kw) for mu in (0.2, 0.5, 0.8)]
        print(f"| {name} | {' / '.join(f'{x[0]:.3f}' for x in r)} | {r[2][1]:.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
