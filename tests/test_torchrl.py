"""TorchRL's PettingZooWrapper on the env: specs, agent death (breakdowns), the episode metrics (README recipe)."""

from __future__ import annotations

import warnings

import pytest

torchrl = pytest.importorskip("torchrl")
torch = pytest.importorskip("torch")

from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import auv_hunt_env  # noqa: E402
from baselines.learn.torchrl import EPISODE_KEYS, FlatEpisodeInfos  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
torch.set_num_threads(1)

# R3 (auv_2) breaks at 30 s = step 60, R6 (auv_5) at 40 s = step 80; random actions with contacts penalised
# (not fatal) so the episode runs to its truncation at step 120.
KW = dict(collision="penalty", max_cycles=120)


def _wrapped(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return PettingZooWrapper(FlatEpisodeInfos(auv_hunt_env.parallel_env("breakdown", **KW)), use_mask=True,
                                 **kw)


def test_check_env_specs():
    check_env_specs(_wrapped(done_on_any=False), seed=0)


def test_default_done_on_any_stops_at_the_first_breakdown():
    env = _wrapped()  # done_on_any defaults to True for parallel envs
    env.set_seed(0)
    td = env.rollout(500, break_when_any_done=True)
    assert td.batch_size[0] == 60
    assert env._env.unwrapped.episode_stats()["breakdowns"] == 1


def test_episode_runs_past_breakdowns_and_metrics_are_reachable():
    env = _wrapped(done_on_any=False)
    env.set_seed(0)
    td = env.rollout(500, break_when_any_done=True)
    n = td.batch_size[0]
    assert n == 120, "the episode must run past both breakdowns to its truncation"
    mask = td["next", "auv", "mask"]
    assert mask[58].all() and not mask[59, 2] and mask[59, [0, 1, 3, 4, 5]].all()  # step 60: R3 drops out
    assert not mask[79, [2, 5]].any()
    assert td["next", "done"][:-1].sum() == 0 and td["next", "done"][-1].item()
    info = td["next", "auv", "info"]
    assert info["episode_done"][:-1].sum() == 0
    last = {k: info[f"episode_{k}"][-1] for k in EPISODE_KEYS}
    alive = [0, 1, 3, 4]  # the AUVs still working at the end carry the metrics
    stats = env._env.unwrapped.episode_stats()
    for k in EPISODE_KEYS:
        assert torch.allclose(last[k][alive], torch.full((4,), float(stats[k]))), k
    assert stats["breakdowns"] == 2 and stats["steps"] == 120


def test_collector_keeps_the_metrics_across_the_reset():
    try:
        from torchrl.collectors import Collector
    except ImportError:  # TorchRL before 0.14
        from torchrl.collectors import SyncDataCollector as Collector

    env = _wrapped(done_on_any=False)
    env.set_seed(1)
    collector = Collector(env, policy=None, frames_per_batch=130, total_frames=130)
    batch = next(iter(collector))
    collector.shutdown()
    done = batch["next", "done"].squeeze(-1)
    ends = done.nonzero().flatten().tolist()
    assert ends == [119], ends
    info = batch["next", "auv", "info"]
    assert info["episode_done"][119, 0].item() == 1.0
    assert info["episode_steps"][119, 0].item() == 120.0
    assert info["episode_breakdowns"][119, 0].item() == 2.0
    assert info["episode_done"][120:].sum() == 0  # the next episode has started
