"""SB3 callbacks: hunt metrics into the logger, a tqdm progress bar, periodic evaluation + checkpoints."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["HuntStatsCallback", "TqdmCallback", "EvalCheckpointCallback", "SaveCallback", "HUNT_KEYS"]

# env episode metric -> logger key under rollout/
HUNT_KEYS = {"success": "success_rate", "hunting_time_s": "hunting_time_s", "captures": "captures",
             "collisions": "collisions", "coverage": "coverage", "breakdowns": "breakdowns"}


class HuntStatsCallback(BaseCallback):
    """Collects `infos[i]["hunt_episode"]` (one per finished env-copy episode) and records the mean over the last
    `window` episodes as rollout/success_rate, rollout/hunting_time_s, ... at the end of every rollout; episodes
    that name their opponent (a targets run) also give rollout/success_vs_OPPONENT (the pursuers' success)."""

    def __init__(self, window: int = 100, verbose: int = 0):
        super().__init__(verbose)
        self.buffer: deque[dict] = deque(maxlen=window)
        self.n_episodes = 0

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            ep = info.get("hunt_episode")
            if ep is not None:
                self.buffer.append(ep)
                self.n_episodes += 1
        return True

    def _on_rollout_end(self) -> None:
        if not self.buffer:
            return
        for src, key in HUNT_KEYS.items():
            self.logger.record(f"rollout/{key}", float(np.mean([float(e[src]) for e in self.buffer])))
        for opp in sorted({e["opponent"] for e in self.buffer if "opponent" in e}):  # a targets run's pool
            won = [float(e["success"]) for e in self.buffer if e.get("opponent") == opp]
            self.logger.record(f"rollout/success_vs_{opp}", float(np.mean(won)))
        self.logger.record("rollout/hunt_episodes", self.n_episodes)


class TqdmCallback(BaseCallback):
    """A tqdm progress bar over the timesteps of this `learn` call (SB3's own needs rich)."""

    def __init__(self, total: int, initial: int = 0):
        super().__init__()
        self.total, self.initial, self.bar = total, initial, None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, initial=self.initial, unit="step", dynamic_ncols=True)
        self._last = self.model.num_timesteps

    def _on_step(self) -> bool:
        n = self.model.num_timesteps
        self.bar.update(n - self._last)
        self._last = n
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


class EvalCheckpointCallback(BaseCallback):
    """Every `every` timesteps: `evaluate_fn(model) -> dict` (success rate printed, logged as eval/...),
    then `on_eval(model, record)` (the trainer saves the checkpoint, history and curve there)."""

    def __init__(self, every: int, evaluate_fn: Callable[[Any], dict], on_eval: Callable[[Any, dict], None],
                 last_eval: int = 0, verbose: int = 1):
        super().__init__(verbose)
        self.every, self.evaluate_fn, self.on_eval = every, evaluate_fn, on_eval
        self.last_eval = last_eval

    def _on_step(self) -> bool:
        if self.every > 0 and self.model.num_timesteps - self.last_eval >= self.every:
            self.run()
        return True

    def run(self) -> dict:
        self.last_eval = self.model.num_timesteps
        res = self.evaluate_fn(self.model)
        rec = {"timesteps": int(self.model.num_timesteps)} | res
        for k, v in res.items():
            if isinstance(v, (int, float)):
                self.logger.record(f"eval/{k}", v)
        for opp, r in res.get("by_opponent", {}).items():  # a targets run against a pool
            self.logger.record(f"eval/success_vs_{opp}", r["success_rate"])
        if self.verbose:
            from tqdm.auto import tqdm

            tqdm.write(f"[eval] timesteps={rec['timesteps']} success_rate={res['success_rate']:.3f} "
                       f"captures={res['captures']:.2f} hunting_time_s={res['hunting_time_s']:.1f}")
        self.on_eval(self.model, rec)
        return rec


class SaveCallback(BaseCallback):
    """Every `every` timesteps (0: never): `save(model)` (the trainer's atomic checkpoint)."""

    def __init__(self, every: int, save: Callable[[Any], None], last: int = 0):
        super().__init__()
        self.every, self.save, self.last = every, save, last

    def _on_step(self) -> bool:
        if self.every > 0 and self.model.num_timesteps - self.last >= self.every:
            self.last = self.model.num_timesteps
            self.save(self.model)
        return True
