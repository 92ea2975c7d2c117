"""An SB3 `VecEnv` over copies of the hunting env: one slot per (env copy, agent of the learning team).

Every slot shares one policy (parameter sharing). Slot order: copy 0's agents in `possible_agents` order, then
copy 1's, and so on (`n_envs * team size` slots).

Agent death (a broken AUV, a caught target when targets learn):
  - the step it dies, its slot reports `done=True`, its last reward, `infos[i]["terminal_observation"]` = its final
    observation, `infos[i]["TimeLimit.truncated"]` = the env's truncation flag, and `infos[i]["episode"]` =
    {"r", "l", "t"} (return, length, wall seconds since the VecEnv was made, as SB3's `Monitor`);
  - from the next step on it is *masked* until its env copy resets: observation all zeros, reward 0.0,
    done False, `infos[i] == {"masked": True}`; its actions are ignored;
  - when the copy's episode ends (every agent done) the copy resets at once (SB3 auto-reset): live slots report
    done as above with their terminal observation; masked slots report `done=True` with
    `terminal_observation` = zeros, `TimeLimit.truncated` False and `"masked": True` but *no* `"episode"` key,
    so the masked stretch is a separate zero-reward pseudo-episode that SB3 neither bootstraps nor counts in
    `ep_rew_mean` / `ep_len_mean`. The observation returned with any done is the first one of the new episode.
  - at the end of each env-copy episode the env's own metrics (success, hunting_time_s, ...) are put once, in
    the info of the copy's first slot, as `infos[i]["hunt_episode"]` (read by `HuntStatsCallback`).

`vec_cls=None`/"dummy" steps the copies in this process; "subproc" runs each copy in its own process
(SB3's `DummyVecEnv` / `SubprocVecEnv` classes are accepted as aliases).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import auv_hunt_env

from .pool import OpponentPool, PoolDraws, opponent_pool

__all__ = ["HuntVecEnv", "make_vec_env", "TEAMS"]

TEAMS = ("pursuers", "targets")


class _Copy:
    """One env copy and the bookkeeping of its team slots (runs in the main process or a worker)."""

    def __init__(self, env_fn: Callable[..., Any], team: str, t_start: float):
        make_draws = getattr(env_fn, "draws", None)  # an opponent pool (`_EnvFactory` of a targets VecEnv)
        self.draws = make_draws() if make_draws is not None else None
        self.env = env_fn() if self.draws is None else env_fn(self.draws.policies[0])
        self.opponent: str | None = None
        self.team = team
        self.names = list(self.env.possible_agents)
        self.k = len(self.names)
        space = self.env.observation_space(self.names[0])
        self.obs_dim = space.shape[0]
        self.zeros = np.zeros(self.obs_dim, space.dtype)
        self.t_start = t_start
        self.alive = np.zeros(self.k, bool)
        self.ret = np.zeros(self.k)
        self.length = np.zeros(self.k, int)

    def spaces(self):
        return self.env.observation_space(self.names[0]), self.env.action_space(self.names[0])

    def reset(self, seed: int | None = None, options: dict | None = None) -> np.ndarray:
        if self.draws is not None:  # this episode's opponent, drawn before the env's reset seeds it
            i = self.draws.draw(seed)
            self.env.unwrapped.pursuer_policy = self.draws.policies[i]
            self.opponent = self.draws.labels[i]
        obs, _ = self.env.reset(seed=seed, options=options)
        self.alive[:] = True
        self.ret[:] = 0.0
        self.length[:] = 0
        return self._stack(obs)

    def _stack(self, obs: dict) -> np.ndarray:
        return np.stack([obs.get(n, self.zeros) for n in self.names])

    def step(self, actions: np.ndarray):
        env, names = self.env, self.names
        act = {n: actions[i] for i, n in enumerate(names) if self.alive[i]}
        obs, rew, term, trunc, info = env.step(act)
        rewards = np.zeros(self.k, np.float32)
        dones = np.zeros(self.k, bool)
        infos: list[dict] = [{"masked": True} for _ in range(self.k)]
        now = round(time.time() - self.t_start, 6)
        for i, n in enumerate(names):
            if not self.alive[i]:
                continue
            r = float(rew[n])
            rewards[i] = r
            self.ret[i] += r
            self.length[i] += 1
            d = {}
            if term[n] or trunc[n]:
                dones[i] = True
                self.alive[i] = False
                d["terminal_observation"] = obs[n]
                d["TimeLimit.truncated"] = bool(trunc[n] and not term[n])
                d["episode"] = {"r": float(self.ret[i]), "l": int(self.length[i]), "t": now}
                if self.opponent is not None:
                    d["episode"]["opponent"] = self.opponent
            infos[i] = d
        out = np.stack([obs[n] if self.alive[i] else self.zeros for i, n in enumerate(names)])
        if not env.agents:  # the copy's episode is over: close masked pseudo-episodes, reset
            for i in range(self.k):
                if not dones[i]:
                    dones[i] = True
                    infos[i] = {"masked": True, "terminal_observation": self.zeros.copy(),
                                "TimeLimit.truncated": False}
            infos[0]["hunt_episode"] = dict(env.episode_stats())
            if self.opponent is not None:
                infos[0]["hunt_episode"]["opponent"] = self.opponent
            out = self.reset()
        return out, rewards, dones, infos

    def call(self, name: str, args, kwargs):
        return getattr(self.env, name)(*args, **kwargs)

    def get(self, name: str):
        return getattr(self.env, name)

    def set(self, name: str, value) -> None:
        setattr(self.env, name, value)


def _worker(remote, parent_remote, payload) -> None:
    import cloudpickle

    parent_remote.close()
    env_fn, team, t_start = cloudpickle.loads(payload)
    c = _Copy(env_fn, team, t_start)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                remote.send(c.step(data))
            elif cmd == "reset":
                remote.send(c.reset(*data))
            elif cmd == "call":
                remote.send(c.call(*data))
            elif cmd == "get":
                remote.send(c.get(data))
            elif cmd == "set":
                remote.send(c.set(*data))
            elif cmd == "spaces":
                remote.send((c.spaces(), c.k))
            elif cmd == "close":
                c.env.close()
                remote.close()
                break
    except (KeyboardInterrupt, EOFError):
        pass


class _Remote:
    """Proxy of a `_Copy` living in a subprocess (same methods, pipe round trips)."""

    def __init__(self, env_fn, team: str, t_start: float, ctx):
        import cloudpickle

        self.remote, work = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(work, self.remote, cloudpickle.dumps((env_fn, team, t_start))),
                                daemon=True)
        self.proc.start()
        work.close()
        self.remote.send(("spaces", None))
        self._spaces, self.k = self.remote.recv()

    def spaces(self):
        return self._spaces

    def send(self, cmd: str, data=None) -> None:
        self.remote.send((cmd, data))

    def recv(self):
        return self.remote.recv()

    def close(self) -> None:
        try:
            self.remote.send(("close", None))
        except (BrokenPipeError, EOFError):
            pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.terminate()


class HuntVecEnv(VecEnv):
    """SB3 VecEnv with one slot per (env copy, team agent); see the module docstring for death and masking."""

    def __init__(self, env_fns: Sequence[Callable[[], Any]], team: str = "pursuers", subproc: bool = False,
                 start_method: str | None = None):
        t_start = time.time()
        self.team = team
        self.subproc = subproc
        if subproc:
            # fork (where available) starts workers without re-importing torch; they only run numpy + pymunk
            ctx = mp.get_context(start_method or ("fork" if "fork" in mp.get_all_start_methods() else "spawn"))
            self.copies = [_Remote(fn, team, t_start, ctx) for fn in env_fns]
        else:
            self.copies = [_Copy(fn, team, t_start) for fn in env_fns]
        self.n_copies = len(self.copies)
        self.k = self.copies[0].k
        obs_space, act_space = self.copies[0].spaces()
        super().__init__(self.n_copies * self.k, obs_space, act_space)
        self._copy_seeds: list[int | None] = [None] * self.n_copies
        self._actions: np.ndarray | None = None
        self.closed = False

    # seeding / reset ------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed copy c with `seed + c` at the next reset; returns the seed of every slot."""
        if seed is None:
            seed = int(np.random.default_rng().integers(0, np.iinfo(np.uint32).max))
        self._copy_seeds = [seed + c for c in range(self.n_copies)]
        return [s for s in self._copy_seeds for _ in range(self.k)]

    def reset(self) -> np.ndarray:
        opts = [self._options[c * self.k] or None for c in range(self.n_copies)]
        args = list(zip(self._copy_seeds, opts, strict=False))
        if self.subproc:
            for r, a in zip(self.copies, args, strict=False):
                r.send("reset", a)
            obs = [r.recv() for r in self.copies]
        else:
            obs = [c.reset(*a) for c, a in zip(self.copies, args, strict=False)]
        self._copy_seeds = [None] * self.n_copies
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.concatenate(obs)

    # stepping -----------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        if self.subproc:
            for c, r in enumerate(self.copies):
                r.send("step", self._actions[c * self.k:(c + 1) * self.k])

    def step_wait(self):
        k, a = self.k, self._actions
        if self.subproc:
            results = [r.recv() for r in self.copies]
        else:
            results = [c.step(a[i * k:(i + 1) * k]) for i, c in enumerate(self.copies)]
        obs, rew, done, infos = zip(*results, strict=False)
        return np.concatenate(obs), np.concatenate(rew), np.concatenate(done), [d for ds in infos for d in ds]

    def close(self) -> None:
        if self.closed:
            return
        for c in self.copies:
            if self.subproc:
                c.close()
            else:
                c.env.close()
        self.closed = True

    # attribute access (per slot index; a slot maps to its copy's env) -------------------
    def _copies_of(self, indices) -> list[int]:
        return [i // self.k for i in self._get_indices(indices)]

    def _ask(self, c: int, cmd: str, data):
        if self.subproc:
            self.copies[c].send(cmd, data)
            return self.copies[c].recv()
        return getattr(self.copies[c], cmd)(*data) if isinstance(data, tuple) else getattr(self.copies[c], cmd)(data)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [self._ask(c, "get", attr_name) for c in self._copies_of(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for c in sorted(set(self._copies_of(indices))):
            self._ask(c, "set", (attr_name, value))

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [self._ask(c, "call", (method_name, method_args, method_kwargs)) for c in self._copies_of(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


class _EnvFactory:
    """Picklable env constructor (one per copy); `draws()`: the copy's own draws of the opponent pool."""

    def __init__(self, cfg, pool: OpponentPool | None):
        self.cfg, self.pool = cfg, pool

    def draws(self) -> PoolDraws | None:
        return PoolDraws(self.pool) if self.pool is not None else None

    def __call__(self, opponent: Any = None):
        return auv_hunt_env.parallel_env(self.cfg, pursuer_policy=opponent)


_VEC_ALIASES = {None: False, "dummy": False, "subproc": True, DummyVecEnv: False, SubprocVecEnv: True}


def make_vec_env(scenario: Any = "comparison", team: str = "pursuers", n_envs: int = 4, seed: int | None = 0,
                 opponent: Any = None, vec_cls: Any = None, **overrides: Any) -> HuntVecEnv:
    """`n_envs` copies of `auv_hunt_env.parallel_env(scenario, **overrides)` as one SB3 VecEnv for `team`.

    `team="targets"` needs `opponent`: a pursuer team policy, a name for `baselines.make`, or a pool (a comma
    list, a list of entries or (entry, weight) pairs, a {entry: weight} dict; see `pool.opponent_pool`), whose
    draw per copy and reset is put in `infos[i]["episode"]["opponent"]` and `["hunt_episode"]["opponent"]`
    (`venv.opponent_pool` holds the pool). `seed` seeds the first reset (copy c gets seed + c); SB3's
    `model = PPO(..., seed=s)` reseeds through `VecEnv.seed`.
    `vec_cls`: None / "dummy" (in process) or "subproc" (one process per copy).
    """
    if team not in TEAMS:
        raise ValueError(f"team must be one of {list(TEAMS)}, got {team!r}")
    if not isinstance(n_envs, int) or isinstance(n_envs, bool) or not 1 <= n_envs <= 256:
        raise ValueError(f"n_envs must be an integer in [1, 256], got {n_envs!r}")
    try:
        subproc = _VEC_ALIASES[vec_cls]
    except (KeyError, TypeError):
        raise ValueError(f"vec_cls must be None, 'dummy', 'subproc', DummyVecEnv or SubprocVecEnv, got {vec_cls!r}") \
            from None
    if "learners" in overrides:
        raise ValueError("learners: set by team= ('pursuers' or 'targets'), do not pass it")
    if isinstance(scenario, auv_hunt_env.HuntConfig):
        cfg = scenario.replace(learners=team, **overrides)
    else:
        cfg = auv_hunt_env.make_scenario(scenario, learners=team, **overrides)
    if team == "targets":
        if opponent is None:
            raise ValueError("opponent: team='targets' needs a pursuer team policy (e.g. opponent='ipf' or "
                             "baselines.make('pf')), got None")
        opponent = opponent_pool(opponent, cfg)
    elif opponent is not None:
        raise ValueError("opponent: only used with team='targets' (the pursuers' targets use built-in behaviour)")
    venv = HuntVecEnv([_EnvFactory(cfg, opponent) for _ in range(n_envs)], team=team, subproc=subproc)
    venv.config = cfg
    venv.opponent_pool = opponent
    if seed is not None:
        venv.seed(seed)
    return venv
