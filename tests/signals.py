"""Smooth test signals shared by the controller-derivative tests."""

import numpy as np

from atcr_mj.control.kinematics import wrap_angle

H = 1e-6


def d(t):
    """A disturbance estimate d̂(t), (1, 3)."""
    return np.array([[0.2 * np.sin(t), 0.1 * np.cos(3 * t), 0.05 * t]])


def d_dot(t):
    """Its derivative."""
    return np.array([[0.2 * np.cos(t), -0.3 * np.sin(3 * t), 0.05]])


def check_m_dot_and_phi_dot(m_of, t: float, shaper, eta_floor: float):
    """At ``t``: ṁ against a central difference of ``m_of``, and the shaper's φ̇ against one
    of ``atan2(m2, m1)``; returns the funnel state (``m_of(t) -> (m, ṁ, fs)``)."""
    m, m_dot, fs = m_of(t)
    assert np.all(np.abs(fs.eta[:, :2]) > 10 * eta_floor)
    assert np.all(np.abs(fs.r[:, :2]) < 0.95)
    fd = (m_of(t + H)[0] - m_of(t - H)[0]) / (2 * H)
    np.testing.assert_allclose(m_dot, fd, rtol=1e-5, atol=1e-6)
    shaper.reset(np.zeros((1, 3)))
    _, _, phi_dot = shaper(m, m_dot)
    phi = [np.arctan2(mm[0, 1], mm[0, 0]) for mm in (m_of(t + H)[0], m_of(t - H)[0])]
    np.testing.assert_allclose(phi_dot, wrap_angle(phi[0] - phi[1]) / (2 * H), rtol=1e-5)
    return fs
