"""The registry of named scenarios. Each is a function returning a :class:`ScenarioConfig`.

``scenarios/<name>.py`` scripts and ``atcr-mj run <name>`` both start from these.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .config import ScenarioConfig
from .errors import ConfigError

REGISTRY: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(fn: Callable[[], ScenarioConfig]) -> Callable[[], ScenarioConfig]:
    REGISTRY[fn.__name__] = fn
    return fn


@scenario
def paper_circle() -> ScenarioConfig:
    """The paper's Sec. IV: circle x = cos t, y = sin t, its disturbances, start (1.3, 1.2)."""
    return ScenarioConfig(
        name="paper_circle",
        description="Paper Sec. IV: unit circle at 1 rad/s, sine+constant disturbances, "
        "start (1.3, 1.2), heading aligned with the first command",
    )


@scenario
def tune_lemniscate() -> ScenarioConfig:
    """Held-out tuning scenario: every default gain was chosen here, not on paper_circle.

    A figure-eight at 0.8 m/s with disturbances of other frequencies, phases and a step,
    started off the path. See tools/tune_gains.py and the README section "Gains".
    """
    cfg = ScenarioConfig(
        name="tune_lemniscate",
        description="Held-out gain tuning: lemniscate, other disturbances, start off the path",
    )
    cfg.reference.kind = "lemniscate"
    cfg.reference.size = 2.0
    cfg.reference.speed = 0.8
    cfg.initial.x, cfg.initial.y = 0.5, -0.8
    cfg.disturbance.paper = False
    cfg.disturbance.sines = [[0, 0.4, 0.7, 1.0], [1, 0.3, 1.3, 0.0], [2, 0.1, 0.5, 0.3]]
    cfg.disturbance.constant = (0.0, 0.1, 0.05)
    cfg.disturbance.step_time = 6.0
    cfg.disturbance.step_value = (0.15, -0.1, 0.0)
    cfg.funnel.rho0 = (1.5, 1.5, 1.0)
    return cfg


# ----------------------------------------------------------------------------- physics

PHYSICS_GAINS: dict[str, str] = {
    # The 1 kHz kinematic gains of the defaults are too fast for a 100 Hz loop closed through
    # wheel drives, skid, a towed load and realistic sensing (period-2 oscillation of ω; an
    # observer fast enough to amplify the EKF's 10 Hz fix corrections). This set was chosen on
    # ``tune_physics`` (tools/tune_gains.py physics, physics_pid, physics_eso), never on the
    # acceptance scenarios.
    "ppc.k1": "1.0",
    "ppc.k1_theta": "4.0",
    "ppc.delta": "0.02",
    "mapper.wheel_accel_max": "100",
    "asmdob.lambda2": "3",
    "asmdob.lambda0": "0.2",
    "asmdob.kd": "0.5",
    "asmdob.delta": "0.02",
    "eso.omega_o": "2",
    "pid.kp": "4.0",
    "pid.ki": "2.0",
    "pid.kp_theta": "2.0",
    "smc.k": "2.0",
    "smc.delta": "0.02",
}


def use_physics(cfg: ScenarioConfig) -> ScenarioConfig:
    """Switch a config to the MuJoCo engine with the 100 Hz gain set above."""
    from .config import apply_override

    cfg.engine = "mujoco"
    cfg.disturbance.paper = False  # the plant makes its own disturbance
    cfg.sensing.mode = "realistic"  # encoders + gyro + delayed lidar fixes, fused by an EKF
    for k, v in PHYSICS_GAINS.items():
        apply_override(cfg, k, v)
    return cfg


def with_engine(cfg: ScenarioConfig, engine: str | None) -> ScenarioConfig:
    """``--engine``: a physics engine on a kinematic scenario also takes the 100 Hz gains and
    realistic sensing; the kinematic engine on a physics scenario has the paper's perfect
    state (it has no wheels for encoders to count)."""
    if engine in ("mujoco", "batch") and cfg.engine == "kinematic":
        use_physics(cfg)
    if engine == "kinematic":
        cfg.sensing.mode = "perfect"
    if engine is not None:
        cfg.engine = engine
    return cfg


def _on_path(cfg: ScenarioConfig) -> ScenarioConfig:
    """Start on the reference at rest, facing along it, with a funnel for small errors.

    Periodic references get a 2 s ramp from rest (a towing robot at rest cannot follow a
    reference that starts at speed).
    """
    from .factory import make_reference

    if cfg.reference.kind != "waypoints":
        cfg.reference.ramp = 2.0
    s = make_reference(cfg).sample(0.0)
    cfg.initial.x, cfg.initial.y = float(s.p[0, 0]), float(s.p[0, 1])
    v = s.v[0] if np.linalg.norm(s.v[0]) > 1e-9 else make_reference(cfg).sample(0.5).v[0]
    cfg.initial.theta = float(np.arctan2(v[1], v[0]))
    cfg.funnel.rho0 = (0.3, 0.3, 0.8)
    cfg.funnel.rho_inf = (0.05, 0.05, 0.3)
    cfg.funnel.k_rho = (1.0, 1.0, 1.0)
    cfg.steady_from = 8.0
    return cfg


@scenario
def tune_physics() -> ScenarioConfig:
    """Held-out physics tuning: figure-eight at 0.5 m/s, μ = 0.6, 2 trolleys."""
    cfg = ScenarioConfig(name="tune_physics", description="Held-out physics gain tuning: "
                         "lemniscate 0.5 m/s, floor mu 0.6, 2 trolleys", duration=20.0)
    cfg.reference.kind = "lemniscate"
    cfg.reference.size = 2.5
    cfg.reference.speed = 0.5
    cfg.trolleys = 2
    cfg.floor.mu = 0.6
    return _on_path(use_physics(cfg))


@scenario
def tow_circle() -> ScenarioConfig:
    """R = 3 m at 0.6 m/s towing 3 trolleys on a dry floor."""
    cfg = ScenarioConfig(name="tow_circle", description="Circle R = 3 m at 0.6 m/s with 3 "
                         "trolleys, floor mu 0.8", duration=40.0)
    cfg.reference.radius = 3.0
    cfg.reference.speed = 0.6
    cfg.trolleys = 3
    cfg.floor.mu = 0.8
    return _on_path(use_physics(cfg))


def polyline_with_arcs(corners: list[tuple[float, float]], radius: float,
                       step: float = 0.25) -> list[list[float]]:
    """Dense waypoints along straight segments joined by circular fillets of ``radius``.

    The cubic spline of :class:`~atcr_mj.control.reference.WaypointPath` through these
    points follows the straights and arcs closely (no overshoot at the corners).
    """
    P = np.asarray(corners, dtype=float)
    pts = [P[0]]
    for i in range(1, len(P) - 1):
        a, b, c = P[i - 1], P[i], P[i + 1]
        u1, u2 = (b - a) / np.linalg.norm(b - a), (c - b) / np.linalg.norm(c - b)
        turn = np.arctan2(u1[0] * u2[1] - u1[1] * u2[0], u1 @ u2)
        d = radius * np.tan(abs(turn) / 2)
        p_in = b - u1 * d
        pts += list(np.linspace(pts[-1], p_in, max(2, int(np.linalg.norm(p_in - pts[-1]) /
                                                         step)))[1:])
        n = np.array([-u1[1], u1[0]]) * np.sign(turn)
        centre = p_in + n * radius
        a0 = np.arctan2(*(p_in - centre)[::-1])
        k = max(3, int(abs(turn) * radius / step))
        ang = a0 + np.sign(turn) * np.linspace(0, abs(turn), k)
        pts += [centre + radius * np.array([np.cos(t), np.sin(t)]) for t in ang[1:]]
    end = P[-1]
    pts += list(np.linspace(pts[-1], end, max(2, int(np.linalg.norm(end - pts[-1]) / step)))[1:])
    out = [pts[0]]
    for p in pts[1:]:  # a fillet may end exactly where the next begins
        if np.linalg.norm(p - out[-1]) > 1e-6:
            out.append(p)
    return [[float(x), float(y)] for x, y in out]


@scenario
def airport_route() -> ScenarioConfig:
    """A concourse route with 3 trolleys: straights, two 90° turns, a U-turn, a wet patch."""
    cfg = ScenarioConfig(name="airport_route", description="Concourse route: straights, 90 "
                         "deg turns, a U-turn, wet patch mu 0.2 on dry 0.8, 3 trolleys, "
                         "<= 1 m/s", duration=50.0)
    cfg.reference.kind = "waypoints"
    # 90° left, 90° left, then a U-turn (two 90° rights of radius 1.5 m), back east
    cfg.reference.waypoints = polyline_with_arcs(
        [(0, 0), (12, 0), (12, 7), (5, 7), (5, 10), (14, 10)], radius=1.5)
    cfg.reference.speed = 1.0
    cfg.reference.accel = 0.3
    cfg.reference.lat_accel = 0.25
    cfg.trolleys = 3
    cfg.floor.mu = 0.8
    cfg.floor.patches = [[4.0, -1.5, 7.5, 1.5, 0.2]]
    return _on_path(use_physics(cfg))


@scenario
def friction_step() -> ScenarioConfig:
    """Straight then a 90° turn; the floor friction drops from 0.8 to 0.2 mid-run."""
    cfg = ScenarioConfig(name="friction_step", description="Straight and turn, floor mu "
                         "0.8 -> 0.2 at t = 10 s, robot alone", duration=22.0)
    cfg.reference.kind = "waypoints"
    cfg.reference.waypoints = polyline_with_arcs([(0, 0), (8, 0), (8, 8)], radius=2.0)
    cfg.reference.speed = 0.8
    cfg.reference.accel = 0.3
    cfg.reference.lat_accel = 0.3
    cfg.floor.mu = 0.8
    cfg.floor.mu_step_time = 10.0
    cfg.floor.mu_step_value = 0.2
    return _on_path(use_physics(cfg))


@scenario
def ice_stress() -> ScenarioConfig:
    """μ = 0.05 with 10 trolleys on the tow circle: the guarantees are expected to fail."""
    cfg = tow_circle()
    cfg.name = "ice_stress"
    cfg.description = "Ice: floor mu 0.05, 10 trolleys, circle R = 3 m at 0.6 m/s"
    cfg.floor.mu = 0.05
    cfg.trolleys = 10
    cfg.duration = 30.0
    return cfg


def get(name: str) -> ScenarioConfig:
    if name not in REGISTRY:
        raise ConfigError("scenario", f"unknown scenario {name!r}; allowed: "
                          f"{', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]()
