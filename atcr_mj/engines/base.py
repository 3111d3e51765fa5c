"""The plant interface every engine implements, and the closed loop they all share.

An engine only advances a plant. :func:`closed_loop` drives any plant with any controller
and observer at the control period ``h`` with zero-order hold. Between plant and control sits
the sensing model (:mod:`atcr_mj.sensing`): the controller and the observer see the
*estimated* pose ``q̂``, never the truth; the trace records both, and metrics use the truth::

    for k = 0 … K:
        truth_k  = plant.truth()                              # q, gyro rate, wheel angles
        q̂_k      = sensing.update(k, truth_k)                 # perfect: q̂ = q
        d̂_k, d̂̇_k = observer.update(q̂_k, u_{k−1}^applied)    # anti-windup: applied input
        u_k      = controller(t_k, q̂_k, ref(t_k), d̂_k, d̂̇_k)  # d̂̇ feeds the analytic φ̇
        u_k^app  = plant.apply(u_k)                           # saturation, wheel mapping
        record tick k (d_true_k: the disturbance of [t_{k−1}, t_k] under u_{k−1}^applied)
        plant.advance(h)                                      # physics substeps / RK4

``d_true_k`` and ``d̂_k`` describe the same period and the same input: the observer's update
at tick ``k`` integrates over ``[t_{k−1}, t_k]`` with ``u_{k−1}``, and so does the plant's
ground truth (see :meth:`Plant.d_true`).

A plant reports divergences (non-finite state, solver warnings, a flipped robot) per
simulation through :meth:`Plant.fault`. A diverged simulation is frozen and its trace ends
at its last healthy tick; the others go on, and the loop stops when none is left.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from ..control.controller import Controller
from ..control.funnel import Funnel
from ..control.kinematics import wrap_angle
from ..control.observer import Observer
from ..control.reference import Reference, RefSample
from ..sensing import Sensing
from ..trace import Trace

Array = np.ndarray


class Plant(Protocol):
    n: int

    def reset(self, q0: Array) -> None: ...

    def truth(self) -> dict[str, Array]:
        """Ground truth the sensing model measures: ``q`` (N, 3) always; physics plants add
        ``yaw_rate`` (N,) and ``wheel_angle`` (N, 4)."""
        ...

    def apply(self, u_cmd: Array, t: float) -> Array: ...

    def advance(self, h: float) -> None: ...

    def d_true(self, t: float) -> Array:
        """The lumped disturbance of the period that ended at ``t`` (zero at ``t = 0``)."""
        ...

    def extras(self) -> dict[str, Array]: ...

    def fault(self) -> list[str | None]: ...


def closed_loop(
    plant: Plant,
    controller: Controller,
    observer: Observer,
    reference: Reference,
    funnel: Funnel,
    duration: float,
    h: float,
    q0: Array,
    make_sensing: Callable[[Plant], Sensing],
    progress: bool = False,
    obs_substeps: int = 1,
) -> Trace:
    """Run the loop above for ``round(duration / h)`` periods and return the trace.

    ``make_sensing(plant)`` builds the sensing model once the plant is reset (it may need
    the plant's geometry, e.g. the wheel radius). With ``obs_substeps = M > 1`` the plant
    advances in ``M`` steps of ``h/M`` per control period and the sensing model and the
    observer update at each of them (``observer_rate = physics``); the controller still
    runs at ``h`` with the input held, and ``d_true`` of the period is the mean of its ``M``
    sub-period values. Sensing and observer must then be built for ``h/M``.
    """
    K = int(round(duration / h))
    n = q0.shape[0]
    plant.reset(q0)
    sensing = make_sensing(plant)
    truth = plant.truth()
    sensing.reset(truth["q"])
    q = sensing.update(0, truth)
    observer.reset(q)
    controller.reset(q)
    u_app = np.zeros((n, 2))
    rec = Trace.allocate(K + 1, n)
    length = np.full(n, K + 1)
    faults: list[str | None] = [None] * n
    bar = _progress(K + 1, progress)
    # time-only quantities, computed once for all ticks (vectorised)
    times = np.arange(K + 1) * h
    refs = reference.sample(times)
    rho = np.array([funnel.rho(t) for t in times])
    bound = funnel.eps * rho
    alive = np.ones(n, dtype=bool)
    d_period: Array | None = None  # d_true of the period that just ended (none at t = 0)
    for k in range(K + 1):
        t = times[k]
        bad = ~(np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(truth["q"]), axis=1))
        for i in np.nonzero(bad & alive)[0]:
            faults[i], length[i], alive[i] = "non-finite state", k, False
        if not alive.any():
            break
        q = np.where(bad[:, None], 0.0, q)  # keep NaN out of the other rows' arithmetic
        d_hat, d_hat_dot = observer.update(q, u_app)
        ref = RefSample(refs.p[k : k + 1], refs.v[k : k + 1], refs.a[k : k + 1])
        out = controller(t, q, ref, d_hat, d_hat_dot)
        u_app = plant.apply(out.u, t)
        rec.put(
            k, t=t, q=truth["q"], q_est=q, p_ref=np.broadcast_to(ref.p, (n, 2)),
            v_ref=np.broadcast_to(ref.v, (n, 2)), phi=out.phi, e=true_error(truth["q"], ref,
                                                                           out.phi),
            e_est=out.e, q_est_cov=sensing.covariance, u=out.u,
            u_applied=u_app, d_true=plant.d_true(t) if d_period is None else d_period,
            d_hat=d_hat,
            rho=rho[k], bound=bound[k], extras=plant.extras(),
        )
        if bar is not None:
            bar.update(1)
        if k == K:
            break
        truth, q, d_period = _substeps(plant, sensing, observer, u_app, h, obs_substeps, k,
                                       alive, faults, length)
        if not alive.any():
            break
    if bar is not None:
        bar.close()
    trace = rec.truncate(int(length.max()))
    trace.lengths = length
    trace.faults = faults
    trace.fault_times = [float(length[i] * h) if faults[i] else None for i in range(n)]
    return trace


def _substeps(plant: Plant, sensing: Sensing, observer: Observer, u_app: Array, h: float,
              m: int, k: int, alive: Array, faults: list, length: Array
              ) -> tuple[dict[str, Array], Array, Array]:
    """One control period as ``m`` sub-steps (``m = 1``: the period itself), sensing at each
    and the observer at each but the last (``u`` held); returns the truth, the estimate and
    ``d_true`` of the period.

    The observer's last update of the period happens at the next control tick, as in the
    single-rate loop; ``d_true`` of the period is the mean of the plant's ``d_true`` at the
    ``m`` sub-ticks (physics: exactly the period mean; kinematic: the mean of the injected
    ``d_v`` at the sub-ticks, where the single-rate loop records ``d_v(t_k)``)."""
    d_sum = np.zeros((len(u_app), 3))
    for j in range(m):
        plant.advance(h / m)
        d_sum += plant.d_true((k + (j + 1) / m) * h)
        msgs = plant.fault()
        for i in np.nonzero(alive)[0]:
            if msgs[i] is not None:
                faults[i], length[i], alive[i] = msgs[i], k + 1, False
        truth = plant.truth()
        q = sensing.update(k * m + j + 1, truth)
        if j < m - 1:
            observer.update(np.where(np.isfinite(q), q, 0.0), u_app)
    return truth, q, d_sum / m


def true_error(q: Array, ref: RefSample, phi: Array) -> Array:
    """``e = [x − x_d, y − y_d, wrap(θ − φ)]`` of the true pose (the controller's own error,
    from the estimate, is recorded as ``e_est``)."""
    e = np.empty_like(q)
    e[:, :2] = q[:, :2] - ref.p
    e[:, 2] = wrap_angle(q[:, 2] - phi)
    return e


def _progress(total: int, enabled: bool):
    """A tqdm bar on a terminal only (none when stderr is not a TTY)."""
    import sys

    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="tick", leave=False)
