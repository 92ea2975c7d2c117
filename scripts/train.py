"""Train a Stable-Baselines3 agent (shared policy) for the pursuers or the targets (= `auv-hunt train`).

    .venv/bin/python scripts/train.py --team pursuers --scenario hunt_small --algo ppo --timesteps 2000000 \\
        --seed 0 --out models/ppo_pursuers_hunt_small
    .venv/bin/python scripts/train.py --evaluate models/NAME --against random,ipf,pf --eval-episodes 50

Logic and every flag (`--help`): baselines/train.py.
"""

import sys

from auv_hunt_env.extras import MissingExtraError
from baselines.learn.train import main

if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:], prog="train.py"))
    except MissingExtraError as e:
        sys.exit(f"train.py: error: {e}")
