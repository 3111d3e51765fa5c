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

The tick itself is :class:`Loop` (``start``, ``observe``, ``apply``, ``record``,
``advance``): :func:`closed_loop` is a thin loop over it with a controller, and the dm_env
environment :mod:`atcr_mj.env` drives the same object with an agent's actions, so a policy
that computes what the controller computes gets the same trace bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from .. import progress
from ..control.compiled import all_finite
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


class Tick(NamedTuple):
    """What control tick ``k`` offers a controller (and the trace records): the truth, the
    estimate ``q̂`` (non-finite rows zeroed), the reference and the observer's output.
    Immutable; a named tuple rather than a frozen dataclass because the loop builds one a
    tick (0.3 µs against 1.2 µs)."""

    k: int
    t: float
    truth: dict[str, Array]
    q: Array
    ref: RefSample
    d_hat: Array
    d_hat_dot: Array


class Loop:
    """The loop of the module docstring one control tick at a time, without its controller.

    :func:`closed_loop` and the dm_env environment (:mod:`atcr_mj.env`, where an agent is
    the controller) both drive it, so they share every line of the tick::

        loop.start()                   # reset plant, sensing and observer; tick 0
        while (tick := loop.observe()) is not None:   # observer update (None: all dead)
            u_app = loop.apply(u)      # the plant's mapping, held over the period
            loop.record(rec, phi, e_est, u)           # optional
            if loop.k == loop.K: break
            loop.advance()             # one period: plant, faults, sensing (sub-steps)

    The time-only quantities (``times``, ``refs``, ``rho``, ``bound``) are computed once,
    vectorised, at construction; ``start()`` may be called again for a new run.

    ``make_sensing(plant)`` builds the sensing model once the plant is reset (it may need
    the plant's geometry, e.g. the wheel radius). With ``obs_substeps = M > 1`` the plant
    advances in ``M`` steps of ``h/M`` per control period and the sensing model and the
    observer update at each of them (``observer_rate = physics``); the controller still
    runs at ``h`` with the input held, and ``d_true`` of the period is the mean of its ``M``
    sub-period values. Sensing and observer must then be built for ``h/M``.
    """

    def __init__(self, plant: Plant, observer: Observer, reference: Reference, funnel: Funnel,
                 duration: float, h: float, q0: Array,
                 make_sensing: Callable[[Plant], Sensing], obs_substeps: int = 1) -> None:
        self.plant, self.observer, self.make_sensing = plant, observer, make_sensing
        self.reference, self.funnel = reference, funnel
        self.h, self.q0, self.m = h, q0, obs_substeps
        self.K = int(round(duration / h))
        self.n = q0.shape[0]
        self.times = np.arange(self.K + 1) * h
        self.refs = reference.sample(self.times)
        self.rho = funnel.prepare(self.times)  # and the controller's per-t funnel constants
        self.bound = funnel.eps * self.rho
        # the times of d_true: tick 0, then the m sub-ticks (k + (j + 1)/m) h of period k
        sub = (np.arange(self.K)[:, None] + np.arange(1, obs_substeps + 1) / obs_substeps) * h
        self.d_times = sub
        self._d_times_all = np.concatenate([[0.0], sub.ravel()])
        self.t_leg = 0.0  # start of the current leg (retarget); 0 for a one-leg run
        self._reference0 = reference  # leg 0: start() returns to it after a multi-leg run

    def retarget(self, reference: Reference, k0: int) -> None:
        """Start a new leg at tick ``k0`` (a multi-leg run, e.g. the collection cycle): from
        ``k0`` on the reference is ``reference`` in the leg's own time ``τ = t − t_{k0}`` and
        the funnel starts again, ``ρ(τ)`` from ``ρ0``. The controller must then be called with
        ``τ = tick.t − loop.t_leg`` (the funnel's table is prepared on ``τ``)."""
        tau = self.times[k0:] - self.times[k0]
        new = reference.sample(tau)
        self.refs.p[k0:], self.refs.v[k0:], self.refs.a[k0:] = new.p, new.v, new.a
        self.rho[k0:] = self.funnel.prepare(tau)
        self.bound[k0:] = self.funnel.eps * self.rho[k0:]
        self.reference, self.t_leg = reference, float(self.times[k0])

    def start(self) -> None:
        """Reset the plant at ``q0``, build and reset the sensing model, reset the observer."""
        n, plant = self.n, self.plant
        if self.t_leg != 0.0:  # a multi-leg run left its last leg in the tables
            self.retarget(self._reference0, 0)
        plant.reset(self.q0)
        expect = getattr(plant, "expect_d_true", None)
        if expect is not None:  # d_true depends on t only (kinematic): evaluated at once
            expect(self._d_times_all)
        self.sensing = self.make_sensing(plant)
        self.truth = plant.truth()
        self.sensing.reset(self.truth["q"])
        self.q = self.sensing.update(0, self.truth)  # the estimate at tick k
        self.observer.reset(self.q)
        self.k = 0
        self.u_app = np.zeros((n, 2))  # the input that acted over the last period
        self.length = np.full(n, self.K + 1)
        self.faults: list[str | None] = [None] * n
        self.alive = np.ones(n, dtype=bool)
        self.n_alive = n  # how many are alive (kept with alive)
        self.d_period: Array | None = None  # d_true of the period that just ended
        self.recorded = 0  # ticks recorded so far

    def observe(self) -> Tick | None:
        """Tick ``k``: the non-finite check, then the observer's update with ``u_{k−1}``;
        ``None`` once no simulation is left."""
        if not self.n_alive:  # every run faulted in the last period
            return None
        k, q, truth = self.k, self.q, self.truth
        if not (all_finite(q) and all_finite(truth["q"])):  # rare: the common case keeps q
            # (the sensing model's own new array of this tick: the tick owns its estimate)
            bad = ~(np.isfinite(q).all(axis=1) & np.isfinite(truth["q"]).all(axis=1))
            for i in np.nonzero(bad & self.alive)[0]:
                self.faults[i], self.length[i], self.alive[i] = "non-finite state", k, False
            self.n_alive = int(self.alive.sum())
            if not self.n_alive:
                return None
            q = np.where(bad[:, None], 0.0, q)  # keep NaN out of the other rows' arithmetic
        d_hat, d_hat_dot = self.observer.update(q, self.u_app)
        r = self.refs
        ref = RefSample(r.p[k : k + 1], r.v[k : k + 1], r.a[k : k + 1])
        self.tick = Tick(k, self.times[k], truth, q, ref, d_hat, d_hat_dot)
        return self.tick

    def apply(self, u: Array) -> Array:
        """Give the plant the command of this tick; returns the applied input."""
        self.u_app = self.plant.apply(u, self.tick.t)
        return self.u_app

    def record(self, rec: Trace, phi: Array, e_est: Array, u: Array) -> None:
        """Record this tick (after :meth:`apply`) with the controller's heading ``φ``, its
        own error ``e_est`` and its command ``u``."""
        tk, k, plant = self.tick, self.k, self.plant
        rec.put(  # the reference, rho, bound and the true error e: at once, in trace()
            k, t=tk.t, q=tk.truth["q"], q_est=tk.q, phi=phi, e_est=e_est,
            q_est_cov=self.sensing.covariance, u=u, u_applied=self.u_app,
            d_true=plant.d_true(tk.t) if self.d_period is None else self.d_period,
            d_hat=tk.d_hat, extras=plant.extras(),
        )
        self.recorded = k + 1

    def advance(self) -> None:
        """One control period with the applied input held; then tick ``k + 1``."""
        self.truth, self.q, self.d_period, killed = _substeps(
            self.plant, self.sensing, self.observer, self.u_app, self.h, self.m, self.k,
            self.alive, self.faults, self.length, self.d_times[self.k])
        self.n_alive -= killed
        self.k += 1

    def trace(self, rec: Trace) -> Trace:
        """The recorded ticks of ``rec`` with each run's length and fault; the time-only
        columns (``p_ref``, ``v_ref``, ``rho``, ``bound``) are written here from the loop's
        tables, as they stand at the end (a leg's :meth:`retarget` only changes the rows
        after the tick that started it, so every recorded row is the one its tick used)."""
        r, K = self.refs, self.recorded
        rec.fill(K, p_ref=r.p, v_ref=r.v, rho=self.rho, bound=self.bound)
        if K and "q" in rec.data:  # e of every recorded tick from its q, p_ref and φ
            rec.data["e"] = pose_error(rec["q"][:K], rec["p_ref"][:K], rec["phi"][:K])
        trace = rec.truncate(self.recorded)
        trace.lengths = np.minimum(self.length, self.recorded)
        trace.faults = list(self.faults)
        trace.fault_times = [float(self.length[i] * self.h) if self.faults[i] else None
                             for i in range(self.n)]
        return trace


class Supervisor(Protocol):
    """What a multi-leg run adds between the ticks of :func:`closed_loop` (the collection
    cycle's phase machine, :mod:`atcr_mj.collect.cycle`). Its plug-in, which says when a
    config engages it and what it adds to metrics, sweeps and the CLI, is a
    :class:`atcr_mj.plugins.supervisors.SupervisorSpec`."""

    finished: bool  # the run is over before its duration

    def extras(self) -> dict[str, Array]:
        """Its per-tick values, recorded with tick ``k``."""
        ...

    def after(self, tick: Tick, k: int) -> None:
        """Its decisions once tick ``k`` is recorded (a new leg starts at ``k + 1``)."""
        ...

    # optional: ``command(out) -> out``, this tick's controller output (a ControlOutput) or
    # the supervisor's in its place: the cycle's heading alignment commands the base, and
    # its heading reference is recorded as ``phi`` (the funnel judges the heading on it)


def closed_loop(loop: Loop, controller: Controller, progress: bool = False,
                supervise: Callable[[Loop], Supervisor] | None = None) -> Trace:
    """Run ``loop`` (see :class:`Loop`) under ``controller`` for its ``K = round(duration /
    h)`` periods and return the trace (``progress``: a bar on a terminal).

    ``supervise(loop)``, called once the loop has started, builds a :class:`Supervisor`
    that records its own extras each tick, acts after each recorded tick and may end the
    run early. The controller sees the time of the current leg, ``t − loop.t_leg``
    (``t_leg = 0`` in a one-leg run, where that is ``t`` exactly)."""
    h = loop.h
    K, n = loop.K, loop.n
    loop.start()
    controller.reset(loop.q)
    sup = supervise(loop) if supervise is not None else None
    command = getattr(sup, "command", None)  # a supervisor may take over the base's command
    rec = Trace.allocate(K + 1, n)
    bar = _progress(K + 1, h, n, progress)
    while (tick := loop.observe()) is not None:
        out = controller(tick.t - loop.t_leg, tick.q, tick.ref, tick.d_hat, tick.d_hat_dot)
        if command is not None:
            out = command(out)
        loop.apply(out.u)
        loop.record(rec, out.phi, out.e, out.u)
        if out.extras:  # the controller's own per-tick values (the NMPC's solve stats)
            rec.put(loop.k, tick.t, out.extras)
        if sup is not None:
            rec.put(loop.k, tick.t, sup.extras())
        bar.update(1)
        if loop.k == K or (sup is not None and sup.finished):
            break
        if sup is not None:
            sup.after(tick, loop.k)
        loop.advance()
    bar.close()
    return loop.trace(rec)


def _substeps(plant: Plant, sensing: Sensing, observer: Observer, u_app: Array, h: float,
              m: int, k: int, alive: Array, faults: list, length: Array, ts: Array
              ) -> tuple[dict[str, Array], Array, Array, int]:
    """One control period as ``m`` sub-steps (``m = 1``: the period itself), sensing at each
    and the observer at each but the last (``u`` held); returns the truth, the estimate,
    ``d_true`` of the period (sampled at the sub-tick times ``ts`` = ``(k + (j + 1)/m) h``)
    and how many runs a fault ended in it.

    The observer's last update of the period happens at the next control tick, as in the
    single-rate loop; ``d_true`` of the period is the mean of the plant's ``d_true`` at the
    ``m`` sub-ticks (physics: exactly the period mean; kinematic: the mean of the injected
    ``d_v`` at the sub-ticks, where the single-rate loop records ``d_v(t_k)``)."""
    if m == 1:  # the hot path (every control-rate run): the loop below for j = 0, without
        # its Python bookkeeping (~1.5 µs a tick, 5 % of a 1 kHz kinematic run); 0.0 + d is
        # the sum's first step (a new array, −0.0 → +0.0) and d / 1 = d
        plant.advance(h)
        d = 0.0 + plant.d_true(float(ts[0]))
        killed = _screen(plant.fault(), k, alive, faults, length)
        truth = plant.truth()
        return truth, sensing.update(k + 1, truth), d, killed
    d_sum = np.zeros((len(u_app), 3))
    killed = 0
    for j in range(m):
        plant.advance(h / m)
        d_sum += plant.d_true(float(ts[j]))
        killed += _screen(plant.fault(), k, alive, faults, length)
        truth = plant.truth()
        q = sensing.update(k * m + j + 1, truth)
        if j < m - 1:
            observer.update(np.where(np.isfinite(q), q, 0.0), u_app)
    return truth, q, d_sum / m, killed


def _screen(msgs: list[str | None], k: int, alive: Array, faults: list, length: Array) -> int:
    """End each live run with a fault message of period ``k`` (its trace: ``k + 1`` ticks);
    returns how many it ended."""
    if msgs.count(None) == len(msgs):  # the common case, no fault, skips the scan
        return 0
    killed = 0
    for i in np.nonzero(alive)[0]:
        if msgs[i] is not None:
            faults[i], length[i], alive[i] = msgs[i], k + 1, False
            killed += 1
    return killed


def true_error(q: Array, ref: RefSample, phi: Array) -> Array:
    """``e = [x − x_d, y − y_d, wrap(θ − φ)]`` of the true pose at one tick (the controller's
    own error, from the estimate, is recorded as ``e_est``): :func:`pose_error` of ``ref.p``."""
    return pose_error(q, ref.p, phi)


def pose_error(q: Array, p_ref: Array, phi: Array) -> Array:
    """``[x − x_d, y − y_d, wrap(θ − φ)]`` with ``q`` (…, 3), ``p_ref`` (…, 2) and ``phi``
    (…) broadcast: a tick's ``(N, …)``, or a whole trace's ``(K, N, …)`` (:meth:`Loop.trace`
    forms the trace's ``e`` at once, element for element what each tick would give)."""
    e = np.empty(np.broadcast_shapes(q.shape, p_ref.shape[:-1] + (3,), phi.shape + (3,)))
    e[..., :2] = q[..., :2] - p_ref
    e[..., 2] = wrap_angle(q[..., 2] - phi)
    return e


def _progress(ticks: int, h: float, runs: int, enabled: bool):
    """The loop's bar, one update per tick: simulated time and real-time factor on a
    terminal (see :func:`atcr_mj.progress.sim_bar`), a no-op otherwise."""
    return progress.sim_bar(ticks, h, show=enabled, runs=runs)
