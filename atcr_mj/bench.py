"""``atcr-mj bench``: parameter benchs on batched physics (being written)."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json")


def cli(args: argparse.Namespace) -> int:
    raise SystemExit("atcr-mj bench: not implemented yet")
