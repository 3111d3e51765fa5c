"""The shipped assets (``models/`` of the repository, installed as the package
``atcr_mj.models``): MJCF files, the ATCR's robot spec and the ``χ(μ)`` calibration, read
through :mod:`importlib.resources` so that editable and regular installs find the same
files."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

PACKAGE = "atcr_mj.models"
ROBOT_ASSET = "atcr.xml"
ROBOT_SPEC_ASSET = "atcr.toml"  # the ATCR as a robot spec (robot.spec = "")
TROLLEY_ASSET = "trolley.xml"
CALIBRATION_ASSET = "calibration.json"


def asset(name: str) -> Traversable:
    """The shipped file ``name`` (e.g. :data:`ROBOT_ASSET`)."""
    return resources.files(PACKAGE).joinpath(name)


def read_text(name: str) -> str:
    """Text of the shipped file ``name``."""
    return asset(name).read_text(encoding="utf-8")


@contextlib.contextmanager
def asset_path(name: str) -> Iterator[Path]:
    """A real file path of the shipped file ``name`` for the duration of the ``with`` (the
    file itself when installed as files, a temporary copy otherwise)."""
    with resources.as_file(asset(name)) as path:
        yield path


def load_calibration(path: str | Path | None = None) -> dict | None:
    """The ``χ(μ)`` calibration at ``path`` (default: the shipped one), ``None`` if absent."""
    source = asset(CALIBRATION_ASSET) if path is None else Path(path)
    if not source.is_file():
        return None
    return json.loads(source.read_text(encoding="utf-8"))


def installed_calibration_file() -> Path:
    """The shipped calibration file as a writable path on disk (for ``calibrate --install``).

    Raises ``OSError`` when the package data is not a plain, writable folder (e.g. a zip).
    """
    folder = resources.files(PACKAGE)
    if not isinstance(folder, Path):
        raise OSError(f"the package data of {PACKAGE} is not a folder on disk")
    if not os.access(folder, os.W_OK):
        raise OSError(f"{folder} is not writable")
    return folder / CALIBRATION_ASSET
