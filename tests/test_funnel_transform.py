"""Property tests of the funnel transform: finite, monotone inside the funnel, never NaN."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from atcr_mj.control.funnel import Funnel, FunnelConfig

finite = st.floats(-1e6, 1e6, allow_nan=False)
any_float = st.floats(allow_nan=True, allow_infinity=True)
times = st.floats(0.0, 100.0)


@settings(max_examples=300, deadline=None)
@given(r1=st.floats(-0.999, 0.999), r2=st.floats(-0.999, 0.999), t=times,
       rho0=st.floats(0.2, 5.0), frac=st.floats(0.01, 0.9), eps=st.floats(0.05, 1.0))
def test_transform_finite_and_monotone_inside(r1, r2, t, rho0, frac, eps):
    f = Funnel(FunnelConfig(rho0=(rho0,) * 3, rho_inf=(rho0 * frac,) * 3, eps=(eps,) * 3))
    b = f.bound(t)[0]
    lo, hi = sorted((r1, r2))
    e = np.array([[lo * b] * 3, [hi * b] * 3])
    fs = f.transform(e, t)
    assert np.all(np.isfinite(fs.eta)) and np.all(np.isfinite(fs.Lambda))
    assert np.all(fs.Lambda > 0)  # dη/de > 0: strictly increasing in e
    assert fs.eta[0, 0] <= fs.eta[1, 0]
    assert not fs.violated.any()


@settings(max_examples=300, deadline=None)
@given(e=st.lists(any_float, min_size=3, max_size=3), t=st.one_of(times, any_float))
def test_transform_never_nan(e, t):
    f = Funnel(FunnelConfig())
    with np.errstate(all="ignore"):
        fs = f.transform(np.array([e]), t if np.isfinite(t) else 0.0)
    for arr in (fs.eta, fs.Lambda, fs.Phi):
        assert np.all(np.isfinite(arr))
    outside = np.abs(np.nan_to_num(np.array(e), nan=0.0)) >= f.bound(0 if not np.isfinite(t)
                                                                     else t)
    np.testing.assert_array_equal(fs.violated[0], outside)
