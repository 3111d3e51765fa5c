"""The replay error of a parameter set averaged over its neighbourhood (issue 28).

One open-loop replay of a skid-steer log is one draw: its RMS error moves 2-4x under a change
of Kp, Ki or the rate limit of 1e-4 (relative), and so does the 8-run mean that
``identify --replay`` reports as a spread (``Kp × (1 ± 1e-4..4e-4)``, one line in parameter
space). This replays a recovery seed's held-out segment ``--draws`` times with Kp, Ki and the
rate limit each × ``(1 + U(±--width))`` (the same draws for every parameter set) and prints
the mean RMS error with its standard error: what separates a twin whose parameters are off
from one whose single run was unlucky (docs/identify-recovery.md).

    .venv/bin/python tools/replay_neighbourhood.py --seed 0                 # the truth
    .venv/bin/python tools/replay_neighbourhood.py --seed 0 --kp 12.1493 --ki 345.053 \\
        --accel 28.1308 --latency 0.0511775                                 # a twin (set.txt)
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from atcr_mj.identify.generate import _robot, generate
from atcr_mj.identify.log import read_log, write_log
from atcr_mj.identify.replay import _replay, held_out
from atcr_mj.world.trolleys import TrolleyConfig

sys.path.insert(0, str(Path(__file__).parent))
from identify_recovery import draw, realised_latency  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--kp", type=float, help="default: the truth's")
    p.add_argument("--ki", type=float, help="default: the truth's")
    p.add_argument("--accel", type=float, help="the rate limit; default: the truth's")
    p.add_argument("--latency", type=float, help="default: the log's (realised)")
    p.add_argument("--draws", type=int, default=48)
    p.add_argument("--width", type=float, default=1e-3)
    p.add_argument("--log", type=Path, help="the seed's log (generated there when missing)")
    a = p.parse_args()
    t = draw(a.seed)
    path = a.log or Path(f"/tmp/replay_neighbourhood_log{a.seed}.npz")
    if not path.exists():
        write_log(path, generate(t)[0])
    log = read_log(path)
    seg = held_out(log)[0]
    truth = _robot(t)
    kp = a.kp if a.kp is not None else truth.speed_kp
    ki = a.ki if a.ki is not None else truth.speed_ki
    acc = a.accel if a.accel is not None else t.wheel_accel_max
    lat = a.latency if a.latency is not None else realised_latency(t)
    trolley = TrolleyConfig(mass=t.trolley_mass, rolling_resistance=t.rolling_resistance)
    d = np.random.default_rng(7).uniform(-a.width, a.width, size=(a.draws, 3))
    rms = np.array([_replay(log, seg, dataclasses.replace(
        truth, speed_kp=kp * (1 + di[0]), speed_ki=ki * (1 + di[1])), trolley,
        acc * (1 + di[2]), lat).rms_xy for di in d]) * 1e3
    print(f"seed {a.seed} Kp {kp:.6g} Ki {ki:.6g} rate limit {acc:.6g} latency {lat:.6g}: "
          f"{a.draws} runs within ±{a.width:g}: mean {rms.mean():.1f} ± "
          f"{rms.std(ddof=1) / np.sqrt(len(rms)):.1f} mm, median {np.median(rms):.1f}, "
          f"min {rms.min():.1f}, max {rms.max():.1f}")


if __name__ == "__main__":
    main()
