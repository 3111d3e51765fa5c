"""``python -m atcr_mj.bench``: the same as ``atcr-mj bench``."""

from __future__ import annotations

import argparse

from .args import add_arguments, cli

if __name__ == "__main__":  # pragma: no cover
    ap = argparse.ArgumentParser(prog="atcr-mj bench")
    add_arguments(ap)
    raise SystemExit(cli(ap.parse_args()))
