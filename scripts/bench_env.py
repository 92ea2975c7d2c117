"""Speed of the default env against its floor and MPE2, AEC cycles/s, cold compile, install size.

    python scripts/bench_env.py --help      (= auv-hunt bench-env; the code: baselines/bench/speed.py)
"""

from baselines.perf.speed import *  # noqa: F403  (record, paired_rates, ... for tests/test_physics.py)
from baselines.perf.speed import main

if __name__ == "__main__":
    main()
