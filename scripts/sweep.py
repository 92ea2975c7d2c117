#!/usr/bin/env python
"""Sweeps of one config field: success rate and hunting time with 95% intervals.

    python scripts/sweep.py                                  # every sweep, 20 episodes per point
    python scripts/sweep.py --sweep comm_range --episodes 50 --seed 1000 --out results/sweeps
    python scripts/sweep.py --resume                         # continue an interrupted run

Writes OUT/<sweep>.json, OUT/<sweep>.png and the episode log OUT/<sweep>.jsonl (default OUT:
docs/results/sweeps). Logic: baselines/bench/sweep.py; the same as `auv-hunt sweep`.
"""

import sys

from baselines.bench.sweep import main

if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except ValueError as e:
        sys.exit(f"sweep.py: error: {e}")
