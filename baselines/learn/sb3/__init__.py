"""Stable-Baselines3 agents for both teams: vector-env adapter, learned team policy, training helpers.

    from baselines.learn.sb3 import make_vec_env, LearnedPolicy
    venv = make_vec_env("comparison", team="pursuers", n_envs=4, seed=0)
    model = PPO("MlpPolicy", venv, seed=0).learn(10_000)
"""

from __future__ import annotations

import sys

from auv_hunt_env.extras import require

require("stable_baselines3", "the Stable-Baselines3 adapter (baselines.learn.sb3)")

from . import features as _features  # noqa: E402
from .callbacks import EvalCheckpointCallback, HuntStatsCallback, TqdmCallback  # noqa: E402
from .checkpoint import save_model  # noqa: E402
from .policy import ALGOS, ChasePolicy, LearnedPolicy, evaluate, load_model, model_paths  # noqa: E402
from .vec_env import TEAMS, HuntVecEnv, make_vec_env  # noqa: E402

# A model saved before this package moved from `baselines.sb3` (models/ppo_pursuers_comparison.zip) names its
# pickled feature extractor `baselines.sb3.features.HuntFeatures`: that name stays importable for a trusted load.
sys.modules.setdefault("baselines.sb3.features", _features)

__all__ = [
    "make_vec_env", "HuntVecEnv", "TEAMS", "LearnedPolicy", "ChasePolicy", "evaluate",
    "load_model", "model_paths", "ALGOS", "HuntStatsCallback", "TqdmCallback", "EvalCheckpointCallback",
    "save_model",
]


def _factory(algo: str | None):
    def make(config=None, path: str | None = None, deterministic: bool = True,
             trust_model_code: bool = False, pin: dict | None = None) -> LearnedPolicy:
        """A saved SB3 model as a team policy, loaded safely (weights + json; see `safe_load`) unless
        `trust_model_code`; refused (`ValueError`) when it does not fit `config`; `pin`: the sha256 the files
        must have (`baselines.learn.modelfile`)."""
        if path is None:
            raise ValueError(f"path: {algo or 'sb3'} policy needs path='models/NAME.zip'")
        return LearnedPolicy.load(path, algo=algo, deterministic=deterministic, trust_model_code=trust_model_code,
                                  config=config, pin=pin)

    return make


# the registry's entries (`baselines.make("ppo", config, path=...)`: "baselines.learn.sb3:ppo", ...)
sb3, ppo, sac, a2c, recurrent_ppo = (_factory(algo) for algo in (None, "ppo", "sac", "a2c", "recurrent_ppo"))
