#!/usr/bin/env python
"""Paired benchmark of the hunting policies (paper Section 3.4, Table 1 and Fig. 8).

    python scripts/benchmark.py                      # comparison, ipf,pf,pf_greedy,pso, 50 paired episodes each, seed 0
    python scripts/benchmark.py --scenario pso_comparison --policies ipf,pso --batches 10
    python scripts/benchmark.py --policies ipf,ppo:models/ppo.zip --episodes 20 --out results/ppo
    python scripts/benchmark.py --resume             # continue an interrupted run in results/

Writes OUT/results.json, OUT/table.md, OUT/metrics.png, OUT/success_per_batch.png,
OUT/trajectories.png and the episode log OUT/partial.jsonl. Logic: baselines/bench/.
"""

import sys

from auv_hunt_env.extras import MissingExtraError
from baselines.bench import main

if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except (ValueError, MissingExtraError) as e:
        sys.exit(f"benchmark.py: error: {e}")
