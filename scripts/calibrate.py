#!/usr/bin/env python
"""Calibrate IPF's degree weights with Optuna's TPE sampler on calibration seeds (100000+, never reported).

    python scripts/calibrate.py                          # 40 trials x 20 episodes, seeds 100000.., resumable
    python scripts/calibrate.py --trials 60 --out docs/results/calibration

Writes OUT/study.journal (the resumable study), OUT/trials.csv and OUT/calibration.json.
Logic: baselines/bench/calibrate.py; the same as `auv-hunt calibrate`.
"""

import sys

from baselines.bench.calibrate import main

if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except ValueError as e:
        sys.exit(f"calibrate.py: error: {e}")
