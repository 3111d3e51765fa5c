"""``atcr-mj sweep``: parameter sweeps on batched physics (being written)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario")


def cli(args: argparse.Namespace) -> int:
    raise SystemExit("atcr-mj sweep: not implemented yet")
