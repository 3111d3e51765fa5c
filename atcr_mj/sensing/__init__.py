"""Sensing and state estimation: what the controller sees instead of the true pose.

Pure numpy, batched over a leading axis ``N`` like :mod:`atcr_mj.control`; no MuJoCo.

* :mod:`.config` — :class:`SensingConfig`: datasheet figures (with sources) and EKF tuning;
* :mod:`.sensors` — wheel encoders (quantised counts), a yaw gyro (bias + white noise) and
  lidar pose fixes that arrive ``fix_latency`` late;
* :mod:`.ekf` — :class:`PoseEKF`, state ``[x, y, θ, b_g]``, gyro-aided odometry prediction
  and delayed-fix fusion by roll-back and re-propagation;
* :mod:`.model` — :class:`Sensing`, the object the closed loop calls every tick.
"""

from __future__ import annotations

from .config import SensingConfig
from .ekf import PoseEKF, nees
from .model import Sensing
from .sensors import Readings, Sensors, encoder_counts

__all__ = ["PoseEKF", "Readings", "Sensing", "SensingConfig", "Sensors", "encoder_counts",
           "nees"]
