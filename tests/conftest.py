"""Shared fixtures: expensive runs happen once per session."""

from __future__ import annotations

import pytest

from atcr_mj import scenarios
from atcr_mj.compare import compare


@pytest.fixture(scope="session")
def paper_circle_results():
    """The four methods of Table 1 on the kinematic paper_circle (10 s, 1 kHz)."""
    return compare(scenarios.get("paper_circle"), out_dir=None, render=False)
