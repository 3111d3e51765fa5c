"""Scenario ``friction_step``; see ``atcr_mj.scenarios.friction_step`` for its definition.

    python scenarios/friction_step.py [--controller pid] [--set key=value ...]

is the same as ``atcr-mj run friction_step``.
"""

import sys

from atcr_mj.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "friction_step", *sys.argv[1:]]))
