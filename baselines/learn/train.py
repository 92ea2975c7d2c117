"""Train a Stable-Baselines3 agent (shared policy) for the pursuers or the targets (`auv-hunt train`).

    .venv/bin/python scripts/train.py --team pursuers --scenario hunt_small --algo ppo --timesteps 2000000 \\
        --seed 0 --out models/ppo_pursuers_hunt_small
    .venv/bin/python scripts/train.py --team targets --scenario evade_small --opponent ipf --timesteps 500000 \\
        --out models/ppo_targets_evade_small
    ... --team targets --opponent ipf,pf,pso   a pool: each episode's pursuers drawn from it (seeded)
    ... --resume                   continue the checkpoint models/NAME.zip up to --timesteps (weights only)
    ... --set collision=penalty --set reward_approach=1.0   HuntConfig overrides (validated)
    .venv/bin/python scripts/train.py --evaluate models/NAME --against random,ipf,pf --eval-episodes 50
                                    evaluate a trained model and scripted policies on its scenario, same seeds

Defaults (baselines/learn/defaults.py, recorded in NAME.json's train.defaults): pursuers on a paper scenario
get reward_crash_remaining=1 (a crash never scores better than surviving; --set reward_crash_remaining=0 warns);
gamma 1 - 4 / max_cycles (0.999 for 4000 steps), gae_lambda 1 - 20 / max_cycles in [0.95, 0.98], whole minibatches.

Scenarios: any auv_hunt_env scenario: the paper's (SCENARIOS) or one for learning from scratch
(TRAINING_SCENARIOS: hunt_small, hunt_corners, hunt_small4, evade_small; see models/README.md).
Writes models/NAME.zip, NAME.json, NAME_curve.png. `main(argv)` is scripts/train.py and `auv-hunt train`;
SB3 and torch are imported only when training or evaluating.
"""

from __future__ import annotations

import argparse
import os

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    import auv_hunt_env
    from baselines.bench.spec import parse_overrides

    ap = argparse.ArgumentParser(prog=prog, description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--team", choices=["pursuers", "targets"])
    ap.add_argument("--evaluate", metavar="MODEL", type=os.path.expanduser,
                    help="evaluate models/NAME instead of training")
    ap.add_argument("--against", default="random,ipf,pf", help="with --evaluate: scripted policies to compare")
    ap.add_argument("--scenario", default="hunt_small",
                    choices=sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS))
    ap.add_argument("--algo", choices=["ppo", "sac", "a2c"], default="ppo")
    ap.add_argument("--timesteps", type=int, default=1_000_000, help="total agent steps (slot steps)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=os.path.expanduser, help="models/NAME (writes NAME.zip, NAME.json, NAME_curve.png)")
    ap.add_argument("--opponent", default=None,
                    help="pursuer policy for --team targets (default ipf), or a comma list (a pool: each training "
                         "episode's opponent drawn from it, seeded; e.g. ipf,pf,pso or ipf,ppo:models/NAME.zip)")
    ap.add_argument("--n-envs", type=int, default=4, help="env copies (default 4)")
    ap.add_argument("--eval-every", type=int, default=50_000, help="timesteps between evaluations (0: only at end)")
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--resume", action="store_true",
                    help="continue the checkpoint models/NAME.zip of the same run (team, scenario, config, algo, "
                         "seed, opponent; refused naming any difference) from its weights only")
    ap.add_argument("--trust-model-code", action="store_true",
                    help="--resume loads the full SB3 object of the checkpoint, which runs code stored in the file "
                         "(only for your own files; default: weights, optimizer state and counters only)")
    ap.add_argument("--save-every", type=int, default=10_000,
                    help="timesteps between checkpoints (atomic; default 10000; 0: only at evaluations)")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="HuntConfig override (repeatable)")
    ap.add_argument("--gamma", type=float, default=None,
                    help="discount (default 1 - 4 / max_cycles, at least 0.99: 0.999 on the paper's scenarios)")
    ap.add_argument("--gae-lambda", type=float, default=None,
                    help="GAE lambda (ppo: default 1 - 20 / max_cycles within [0.95, 0.98]; a2c: SB3's 1.0)")
    ap.add_argument("--n-steps", type=int, default=None,
                    help="rollout steps per slot (default: about 4096 samples, a multiple of --batch-size)")
    ap.add_argument("--batch-size", type=int, default=None, help="minibatch size (default ppo 512, sac 256)")
    ap.add_argument("--vec-cls", choices=["dummy", "subproc"], default=None)
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (1 prints the logger tables)")
    a = ap.parse_args(argv)
    if a.evaluate:
        try:
            return _evaluate(a, parse_overrides(a.set))
        except ValueError as e:  # a bad --set value or a model file that does not fit, named: one line
            ap.error(str(e))
    if a.team is None or a.out is None:
        ap.error("--team and --out are required for training")
    from baselines.learn.sb3.training import train  # SB3 and torch: only now

    try:
        overrides = parse_overrides(a.set)
        rec = train(a.team, a.scenario, a.algo, a.timesteps, a.seed, a.out, opponent=a.opponent, n_envs=a.n_envs,
                    eval_every=a.eval_every, eval_episodes=a.eval_episodes, resume=a.resume, overrides=overrides,
                    vec_cls=a.vec_cls, progress=not a.no_progress, verbose=a.verbose, save_every=a.save_every,
                    trust_model_code=a.trust_model_code,
                    hyper=dict(gamma=a.gamma, gae_lambda=a.gae_lambda, n_steps=a.n_steps, batch_size=a.batch_size))
    except ValueError as e:
        ap.error(str(e))
    last = rec["history"][-1]
    print(f"[train] done: {rec['timesteps_done']} timesteps in {rec['wall_time_s']:.0f} s; "
          f"final eval success_rate={last['success_rate']:.3f} over {last['episodes']} episodes -> {a.out}.zip")
    return 0


def _evaluate(a, overrides: dict) -> int:
    import time

    from baselines.bench.atomic import write_json
    from baselines.learn.sb3 import model_paths
    from baselines.learn.sb3.training import compare

    t = time.perf_counter()
    res = compare(a.evaluate, [n for n in a.against.split(",") if n], episodes=a.eval_episodes, overrides=overrides)
    for name, r in res.items():
        print(f"{name:32s} success_rate={r['success_rate']:.3f} hunting_time_s={r['hunting_time_s']:.1f} "
              f"captures={r['captures']:.2f} collisions={r['collisions']:.2f} (n={r['episodes']})")
    zip_path, _ = model_paths(a.evaluate)
    write_json(zip_path.with_name(zip_path.stem + "_eval.json"),
               {"seed": 20_000, "overrides": {k: repr(v) for k, v in overrides.items()}, "results": res})
    print(f"[evaluate] {time.perf_counter() - t:.0f} s")
    return 0

