"""Imitation from a scripted teacher (IPF) on SB3's own policy classes: demonstrations, BC, DAgger.

    demos = collect("cur1_open50", episodes=40, seed=100_000, workers=2)            # IPF drives, IPF labels
    policy = new_policy(cfg)                                                        # SB3 MlpPolicy / LSTM
    bc_train(policy, demos, epochs=5)                                               # NLL + MSE on the mean
    more = collect("cur1_open50", episodes=20, seed=110_000, learner=policy_state(policy))   # DAgger round

Seeds: demonstrations use 100000+ (disjoint from the benchmark's 0-49 / 1000-1049 and the evaluations'
10000+ / 20000+). Each episode is seeded; workers are processes (spawned: torch is loaded in them only when
the learner drives).

DAgger (`learner=` weights): the learner's actions drive the team, with `collision="penalty"` so a contact does
not end the episode; the teacher runs in *shadow mode*: it is fed the learner's trajectory observations
every step (IPF is stateful: assignment, explore goals, sonar memory, escape timers) and its action is the
label. `beta` is the chance per step that the teacher's action is executed instead (0: learner only).

The teacher is a `--policies`-style entry, `NAME[key=value;...]`; the suffix `_markov` on the name (for
example `ipf_markov[ring_staging=false]`) resets the policy's private state before every decision, so its action
is a function of the current observations alone (what a memoryless learner can know). `MARKOV_IPF` is the
teacher the pipeline uses: IPF without the four rules that need memory (sonar memory, local escape, waiting
ring, ring staging), which the ablation shows IPF does not need on `comparison`.
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

import numpy as np

import auv_hunt_env
import baselines

__all__ = ["MarkovTeacher", "MARKOV_IPF", "make_teacher", "collect", "new_policy", "policy_state", "load_policy_state",
           "bc_train", "thin", "discounted_returns", "DEMO_SEED"]

DEMO_SEED = 100_000
STEP_ARRAYS = ("obs", "act", "agent", "step", "reward", "done")  # one row per agent-step
ARRAYS = STEP_ARRAYS + ("episode",)  # a demonstration set's arrays (beside its `stats` and `seeds` lists)


class MarkovTeacher:
    """A scripted team policy whose private state is reset before every decision."""

    def __init__(self, policy: Any):
        self.policy = policy

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed=seed)

    def act(self, observations: dict) -> dict:
        self.policy.reset(seed=0)
        return self.policy.act(observations)


MARKOV_IPF = "ipf_markov[sonar_memory=false;local_escape=false;waiting_ring=false;ring_staging=false]"


def make_teacher(text: str, cfg) -> Any:
    """The team policy of a teacher entry `NAME[key=value;...]` (`NAME_markov`: state reset every decision)."""
    from baselines.bench.spec import parse_policies

    (spec,) = parse_policies(text)
    name, markov = (spec.name[:-len("_markov")], True) if spec.name.endswith("_markov") else (spec.name, False)
    policy = baselines.make(name, config=cfg, **dict(spec.params))
    return MarkovTeacher(policy) if markov else policy


def _config(stage: Any, overrides: dict | None) -> Any:
    cfg = stage if isinstance(stage, auv_hunt_env.HuntConfig) else auv_hunt_env.make_scenario(stage)
    return cfg.replace(**(overrides or {}))


# demonstrations ------------------------------------------------------------------------------------


def _episode(args: tuple) -> dict[str, np.ndarray]:
    """One seeded episode: teacher labels every step; the learner (weights) or the teacher drives."""
    cfg, seed, teacher_name, learner, beta = args
    env = auv_hunt_env.parallel_env(cfg)
    teacher = make_teacher(teacher_name, cfg)
    policy = None
    if learner is not None:
        import torch

        torch.set_num_threads(1)
        policy = load_policy_state(learner, env)
        recurrent = _is_recurrent(policy)
        state = None
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    teacher.reset(seed=seed)
    names = list(env.possible_agents)
    rows: dict[str, list] = {k: [] for k in STEP_ARRAYS}
    step = 0
    starts = np.ones(len(names), bool)
    while env.agents:
        label = teacher.act(obs)
        act = label
        if policy is not None:
            batch = np.stack([obs.get(n, np.zeros(env.observation_space(names[0]).shape, np.float32)) for n in names])
            if recurrent:
                a, state = policy.predict(batch, state=state, episode_start=starts, deterministic=True)
            else:
                a, _ = policy.predict(batch, deterministic=True)
            starts[:] = False
            mine = {n: a[i] for i, n in enumerate(names) if n in obs}
            act = label if rng.random() < beta else mine
        present = list(obs)
        out = env.step(act)
        nobs, rew, term, trunc = out[0], out[1], out[2], out[3]
        for n in present:
            rows["obs"].append(obs[n])
            rows["act"].append(np.asarray(label[n], np.float32))
            rows["agent"].append(names.index(n))
            rows["step"].append(step)
            rows["reward"].append(rew.get(n, 0.0))
            rows["done"].append(bool(term.get(n, False) or trunc.get(n, False)))
        obs = {a: nobs[a] for a in env.agents}
        step += 1
    stats = env.episode_stats()
    env.close()
    return {"obs": np.asarray(rows["obs"], np.float32), "act": np.asarray(rows["act"], np.float32),
            "agent": np.asarray(rows["agent"], np.int16), "step": np.asarray(rows["step"], np.int32),
            "reward": np.asarray(rows["reward"], np.float32), "done": np.asarray(rows["done"], bool),
            "seed": seed, "stats": stats}


def collect(stage: Any, episodes: int, seed: int = DEMO_SEED, workers: int = 2, teacher: str = "ipf",
            learner: dict | None = None, beta: float = 0.0, overrides: dict | None = None,
            progress: bool = False) -> dict[str, Any]:
    """`episodes` seeded episodes (seeds seed, seed+1, ...) of `stage` in `workers` processes.

    Returns concatenated arrays `obs` (N, D), `act` (N, 2) teacher labels, `episode` (N,) index, `agent`,
    `step`, `reward`, `done`, and `stats` (one episode_stats per episode). `learner`: `policy_state(policy)` to
    drive with (DAgger; the env then uses collision="penalty").
    """
    cfg = _config(stage, overrides)
    if learner is not None:
        cfg = cfg.replace(collision="penalty")
    jobs = [(cfg, seed + e, teacher, learner, beta) for e in range(episodes)]
    if workers <= 1:
        res = [_episode(j) for j in jobs]
    else:
        with mp.get_context("spawn").Pool(workers) as pool:
            it = pool.imap(_episode, jobs, chunksize=1)
            if progress:
                from tqdm.auto import tqdm

                it = tqdm(it, total=len(jobs), desc=f"demos {cfg.scenario}", unit="ep")
            res = list(it)
    return _concat(res)


def _concat(res: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {k: np.concatenate([r[k] for r in res]) for k in STEP_ARRAYS}
    out["episode"] = np.concatenate([np.full(len(r["obs"]), e, np.int32) for e, r in enumerate(res)])
    out["stats"] = [r["stats"] for r in res]
    out["seeds"] = [r["seed"] for r in res]
    return out


def merge(*sets: dict[str, Any]) -> dict[str, Any]:
    """Demonstration sets one after the other (episode indices renumbered)."""
    out: dict[str, Any] = {}
    base = 0
    eps = []
    for s in sets:
        eps.append(s["episode"] + base)
        base += int(s["episode"].max()) + 1 if len(s["episode"]) else 0
    for k in STEP_ARRAYS:
        out[k] = np.concatenate([s[k] for s in sets])
    out["episode"] = np.concatenate(eps)
    out["stats"] = [x for s in sets for x in s["stats"]]
    out["seeds"] = [x for s in sets for x in s["seeds"]]
    return out


def thin(demos: dict[str, Any], stride: int, sonar: slice, sonar_range: float, near_m: float = 3.0) -> dict[str, Any]:
    """Every `stride`-th step of each trajectory, and every step whose nearest sonar hit is within `near_m`
    metres (`sonar`: the observation's sonar columns, normalised by `sonar_range`): consecutive teacher steps
    are nearly the same sample, the rare steps beside an obstacle are the ones a clone gets wrong."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    near = demos["obs"][:, sonar].min(1) * sonar_range < near_m
    keep = (demos["step"] % stride == 0) | near
    return {k: demos[k][keep] for k in ARRAYS} | {"stats": demos["stats"], "seeds": demos["seeds"]}


def discounted_returns(demos: dict[str, Any], gamma: float = 0.99) -> np.ndarray:
    """(N,) discounted return of each sample along its (episode, agent) trajectory."""
    ret = np.zeros(len(demos["reward"]), np.float32)
    key = demos["episode"].astype(np.int64) * 1000 + demos["agent"]
    order = np.lexsort((demos["step"], key))
    g, last = 0.0, None
    for i in order[::-1]:
        if key[i] != last:
            g, last = 0.0, key[i]
        g = demos["reward"][i] + gamma * g
        ret[i] = g
    return ret


# policies --------------------------------------------------------------------------------------


def _is_recurrent(policy: Any) -> bool:
    return hasattr(policy, "lstm_actor")


def new_policy(cfg: Any, recurrent: bool = False, net_arch: tuple[int, ...] = (256, 256), lstm: int = 64,
               lr: float = 3e-4, seed: int = 0, features: bool = False) -> Any:
    """A fresh SB3 actor-critic policy (MlpPolicy, or sb3-contrib's MlpLstmPolicy) for the pursuers of a config;
    `features`: the egocentric `features.HuntFeatures` extractor in front of the MLP."""
    import torch

    env = auv_hunt_env.parallel_env(cfg)
    obs_space, act_space = env.observation_space("auv_0"), env.action_space("auv_0")
    torch.manual_seed(seed)
    kw: dict[str, Any] = {"net_arch": dict(pi=list(net_arch), vf=list(net_arch))}
    if features:
        from .features import policy_kwargs

        kw |= policy_kwargs(env.config)
    if recurrent:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

        return RecurrentActorCriticPolicy(obs_space, act_space, lambda _: lr, **kw, **recurrent_kwargs(lstm))
    from stable_baselines3.common.policies import ActorCriticPolicy

    return ActorCriticPolicy(obs_space, act_space, lambda _: lr, **kw)


def recurrent_kwargs(lstm: int = 64) -> dict[str, Any]:
    """The LSTM policy's options used throughout (one actor LSTM; the critic is an MLP on the features)."""
    return {"lstm_hidden_size": lstm, "enable_critic_lstm": False}


def policy_state(policy: Any) -> dict[str, Any]:
    """A picklable description of `policy` (spaces, kwargs, weights) for worker processes."""
    kw = policy._get_constructor_parameters()
    if _is_recurrent(policy):  # not among sb3-contrib's constructor parameters
        kw |= {"lstm_hidden_size": policy.lstm_actor.hidden_size, "n_lstm_layers": policy.lstm_actor.num_layers,
               "enable_critic_lstm": policy.lstm_critic is not None, "shared_lstm": policy.shared_lstm}
    return {"recurrent": _is_recurrent(policy), "kwargs": kw,
            "weights": {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}}


def load_policy_state(state: dict[str, Any], env: Any = None) -> Any:
    import torch

    kw = dict(state["kwargs"])
    if state["recurrent"]:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy as cls
    else:
        from stable_baselines3.common.policies import ActorCriticPolicy as cls
    pol = cls(**kw)
    pol.load_state_dict({k: torch.as_tensor(v) for k, v in state["weights"].items()})
    pol.set_training_mode(False)
    return pol


def bc_train(policy: Any, demos: dict[str, Any], epochs: int = 5, batch_size: int = 1024, lr: float = 1e-3,
             seq_len: int = 32, value_targets: np.ndarray | None = None, val_fraction: float = 0.05,
             seed: int = 0, log_std: float | None = -1.0, shuffle_columns: slice | None = None,
             augment: Any = None, progress: bool = False) -> dict[str, list[float]]:
    """Behaviour cloning on `policy` (SB3 ActorCriticPolicy or RecurrentActorCriticPolicy) in place.

    Loss: MSE between the policy's mean action and the label, plus 0.5 x the value loss against
    `value_targets` (discounted returns, if given). Recurrent policies train on windows of `seq_len` steps of
    one agent's trajectory (LSTM state zero at each window start). Episodes, not samples, are split into
    train / validation. `log_std`: set the Gaussian's log std after training (exploration for PPO).
    `shuffle_columns`: observation columns (the AUV's own velocity) permuted across each training batch, so the
    clone cannot copy its previous action from its velocity (the "copycat" shortcut of behaviour cloning: a
    teacher's action is close to its last one, which the velocity shows; cloned with it, the policy keeps going
    where it was going and does not start from rest). `augment`: a `symmetry.Symmetries` of the layout; each
    training sample is seen through one of the square's eight symmetries drawn at random (both: MLP only).
    Returns {"train_mse": [...], "val_mse": [...]} per epoch.
    """
    import torch
    import torch.nn.functional as F

    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(demos["obs"])
    act = torch.as_tensor(np.clip(demos["act"], -1, 1))
    vt = None if value_targets is None else torch.as_tensor(value_targets, dtype=torch.float32)
    eps = np.unique(demos["episode"])
    val_eps = set(rng.choice(eps, max(1, int(len(eps) * val_fraction)), replace=False).tolist()) if len(eps) > 1 \
        else set()
    is_val = np.isin(demos["episode"], list(val_eps))
    recurrent = _is_recurrent(policy)
    if recurrent and (shuffle_columns is not None or augment is not None):
        raise ValueError("shuffle_columns and augment are for MLP policies, not a recurrent one")
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    policy.set_training_mode(True)
    if recurrent:
        windows = _windows(demos, seq_len)
        train_units = [w for w in windows if not is_val[w[0]]]
        val_units = [w for w in windows if is_val[w[0]]]
    else:
        train_units = np.flatnonzero(~is_val)
        val_units = np.flatnonzero(is_val)
    hist: dict[str, list[float]] = {"train_mse": [], "val_mse": []}

    def run(units, train: bool) -> float:
        total, n = 0.0, 0
        if recurrent:
            per = max(1, batch_size // seq_len)
            order = rng.permutation(len(units)) if train else np.arange(len(units))
            batches = [[units[i] for i in order[k:k + per]] for k in range(0, len(order), per)]
        else:
            order = rng.permutation(units) if train else units
            batches = [order[k:k + batch_size] for k in range(0, len(order), batch_size)]
        it = batches
        if progress and train:
            from tqdm.auto import tqdm

            it = tqdm(batches, desc="bc", unit="batch", leave=False)
        for b in it:
            with torch.set_grad_enabled(train):
                if recurrent:
                    idx, mask = _pad_windows(b, seq_len)
                    mean, value = _recurrent_forward(policy, obs[idx], len(b), seq_len)
                    m = torch.as_tensor(mask)
                    err = ((mean - act[idx]) ** 2).sum(-1)
                    loss = (err * m).sum() / m.sum()
                    if vt is not None:
                        loss = loss + 0.5 * (((value.flatten() - vt[idx]) ** 2) * m).sum() / m.sum()
                    k = float(m.sum())
                else:
                    idx = torch.as_tensor(b)
                    x, y = obs[idx], act[idx]
                    if train and augment is not None:
                        x, y = augment.random_batch(x, y, gen)
                    if train and shuffle_columns is not None:
                        x = x.clone()
                        x[:, shuffle_columns] = x[torch.randperm(len(x), generator=gen), shuffle_columns]
                    features = policy.extract_features(x, policy.pi_features_extractor)
                    latent_pi, latent_vf = policy.mlp_extractor(features)
                    mean = policy.action_net(latent_pi)
                    err = ((mean - y) ** 2).sum(-1)
                    loss = err.mean()
                    if vt is not None:
                        loss = loss + 0.5 * F.mse_loss(policy.value_net(latent_vf).flatten(), vt[idx])
                    k = len(b)
            if train:
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
                opt.step()
            total += float(err.detach().sum() if not recurrent else (err.detach() * m).sum())
            n += k
        return total / max(n, 1)

    for _ in range(epochs):
        hist["train_mse"].append(run(train_units, True))
        hist["val_mse"].append(run(val_units, False) if len(val_units) else float("nan"))
    policy.set_training_mode(False)
    if log_std is not None and hasattr(policy, "log_std"):
        with torch.no_grad():
            policy.log_std.fill_(log_std)
    return hist


def _windows(demos: dict[str, Any], seq_len: int) -> list[np.ndarray]:
    """Index arrays of consecutive steps of one (episode, agent) trajectory, at most `seq_len` long."""
    key = demos["episode"].astype(np.int64) * 1000 + demos["agent"]
    order = np.lexsort((demos["step"], key))
    ks = key[order]
    cuts = np.flatnonzero(np.diff(ks)) + 1
    out = []
    for traj in np.split(order, cuts):
        out += [traj[k:k + seq_len] for k in range(0, len(traj), seq_len)]
    return out


def _pad_windows(batch: list[np.ndarray], seq_len: int) -> tuple[np.ndarray, np.ndarray]:
    """(n_seq * seq_len,) indices sequence-major (each window padded with its last index) and the 0/1 mask."""
    idx = np.empty((len(batch), seq_len), np.int64)
    mask = np.zeros((len(batch), seq_len), np.float32)
    for s, w in enumerate(batch):
        idx[s, :len(w)] = w
        idx[s, len(w):] = w[-1]
        mask[s, :len(w)] = 1.0
    return idx.reshape(-1), mask.reshape(-1)


def _recurrent_forward(policy: Any, obs, n_seq: int, seq_len: int):
    """Mean actions and values of sb3-contrib's recurrent policy over `n_seq` windows (sequence-major)."""
    import torch

    features = policy.extract_features(obs, policy.pi_features_extractor if not policy.share_features_extractor
                                       else policy.features_extractor)
    if isinstance(features, tuple):
        pi_f, vf_f = features
    else:
        pi_f = vf_f = features
    h = policy.lstm_actor.hidden_size
    layers = policy.lstm_actor.num_layers
    zeros = (torch.zeros(layers, n_seq, h), torch.zeros(layers, n_seq, h))

    def run(lstm, f):
        x = f.reshape(n_seq, seq_len, -1).swapaxes(0, 1)  # (L, n_seq, dim)
        out, _ = lstm(x, zeros)
        return out.swapaxes(0, 1).reshape(n_seq * seq_len, -1)

    latent_pi = run(policy.lstm_actor, pi_f)
    if policy.lstm_critic is not None:
        latent_vf = run(policy.lstm_critic, vf_f)
    elif policy.shared_lstm:
        latent_vf = latent_pi.detach()
    else:
        latent_vf = policy.critic(vf_f)
    latent_pi = policy.mlp_extractor.forward_actor(latent_pi)
    latent_vf = policy.mlp_extractor.forward_critic(latent_vf)
    return policy.action_net(latent_pi), policy.value_net(latent_vf)
