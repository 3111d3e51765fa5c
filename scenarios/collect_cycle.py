"""Scenario ``collect_cycle``; see ``atcr_mj.scenarios.collect_cycle`` for its definition.

    python scenarios/collect_cycle.py [--controller pid] [--set key=value ...]

is the same as ``atcr-mj run collect_cycle``.
"""

import sys

from atcr_mj.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "collect_cycle", *sys.argv[1:]]))
