"""The plant interface every engine implements, and the closed loop they all share.

An engine only advances a plant. :func:`closed_loop` drives any plant with any controller
and observer at the control period ``h`` with zero-order hold::

    for k = 0 … K:
        q_k      = plant.measure()
        d̂_k      = observer.update(q_k, u_{k−1}^applied)      # anti-windup: applied input
        u_k      = controller(t_k, q_k, ref(t_k), d̂_k)
        u_k^app  = plant.apply(u_k)                           # saturation, wheel mapping
        record tick k
        plant.advance(h)                                      # physics substeps / RK4

A plant reports a divergence (non-finite state, solver warnings, a flipped robot) through
:meth:`Plant.fault`; the loop then stops and the trace keeps every finite tick before it.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..control.controller import Controller
from ..control.funnel import Funnel
from ..control.observer import Observer
from ..trace import Trace

Array = np.ndarray


class Plant(Protocol):
    n: int

    def reset(self, q0: Array) -> None: ...

    def measure(self) -> Array: ...

    def apply(self, u_cmd: Array, t: float) -> Array: ...

    def advance(self, h: float) -> None: ...

    def d_true(self, t: float) -> Array: ...

    def extras(self) -> dict[str, Array]: ...

    def fault(self) -> str | None: ...


def closed_loop(
    plant: Plant,
    controller: Controller,
    observer: Observer,
    reference,
    funnel: Funnel,
    duration: float,
    h: float,
    q0: Array,
    progress: bool = False,
) -> Trace:
    """Run the loop above for ``round(duration / h)`` periods and return the trace."""
    K = int(round(duration / h))
    n = q0.shape[0]
    plant.reset(q0)
    q = plant.measure()
    observer.reset(q)
    controller.reset(q)
    u_app = np.zeros((n, 2))
    rec = Trace.allocate(K + 1, n)
    fault: str | None = None
    bar = _progress(K + 1, progress)
    last = -1
    for k in range(K + 1):
        t = k * h
        if not np.all(np.isfinite(q)):
            fault = "non-finite state"
            break
        d_hat, d_hat_dot = observer.update(q, u_app)
        ref = reference.sample(t)
        out = controller(t, q, ref, d_hat, d_hat_dot)
        u_app = plant.apply(out.u, t)
        rec.put(
            k, t=t, q=q, p_ref=ref.p, v_ref=ref.v, phi=out.phi, e=out.e, u=out.u,
            u_applied=u_app, d_true=plant.d_true(t), d_hat=d_hat,
            rho=funnel.rho(t), bound=funnel.bound(t), extras=plant.extras(),
        )
        last = k
        if bar is not None:
            bar.update(1)
        if k == K:
            break
        plant.advance(h)
        fault = plant.fault()
        if fault is not None:
            break
        q = plant.measure()
    if bar is not None:
        bar.close()
    trace = rec.truncate(last + 1)
    trace.fault = fault
    trace.fault_time = (last + 1) * h if fault else None
    return trace


def _progress(total: int, enabled: bool):
    """A tqdm bar on a terminal only (none when stderr is not a TTY)."""
    import sys

    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="tick", leave=False)
