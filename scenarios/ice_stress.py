"""Scenario ``ice_stress``; see ``atcr_mj.scenarios.ice_stress`` for its definition.

    python scenarios/ice_stress.py [--controller pid] [--set key=value ...]

is the same as ``atcr-mj run ice_stress``.
"""

import sys

from atcr_mj.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "ice_stress", *sys.argv[1:]]))
