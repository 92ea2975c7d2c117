"""A short demo: `python -m auv_hunt_env [--scenario one_target] [--seed 0] [--out auv_hunt_demo.png]`.

Runs one episode with seeded random actions, prints the episode's metrics and saves the last frame as a PNG.
`auv-hunt demo` (the `baselines` package) plays the same episode with the paper's IPF controller; the env
package never imports `baselines`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def main(argv: list[str] | None = None, prog: str = "python -m auv_hunt_env",
         team_policy: tuple[str, Callable[[Any], Any]] | None = None, description: str | None = None) -> int:
    """Run the demo; `team_policy` = (name, factory(config) -> team policy) plays the pursuers (default: seeded
    random actions); `description`: the help's text (default: this module's docstring)."""
    import auv_hunt_env

    names = sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS)
    ap = argparse.ArgumentParser(prog=prog, description=description or __doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="one_target", help=f"one of {', '.join(names)} (default one_target)")
    ap.add_argument("--seed", type=int, default=0, help="episode seed, 0 .. 2**32-1 (default 0)")
    ap.add_argument("--out", default="auv_hunt_demo.png", help="PNG file for the last frame")
    a = ap.parse_args(argv)
    if a.scenario not in names:
        ap.error(f"--scenario must be one of {names}, got {a.scenario!r}")
    if not 0 <= a.seed < 2**32:
        ap.error(f"--seed must be in [0, 2**32 - 1], got {a.seed}")
    out = Path(a.out)
    if out.suffix.lower() != ".png":
        ap.error(f"--out must be a .png file, got {a.out!r}")
    if out.parent != Path() and not out.parent.is_dir():
        ap.error(f"--out: directory {out.parent} does not exist")

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    from auv_hunt_env.extras import MissingExtraError, require

    try:  # the frame needs the render and bench extras; the episode runs without them
        require("pygame", "the demo's frame")
        require("matplotlib", "the demo's PNG")
        render_mode, no_frame = "rgb_array", None
    except MissingExtraError as e:
        render_mode, no_frame = None, str(e)
    env = auv_hunt_env.parallel_env(a.scenario, render_mode=render_mode)
    policy, name = (None, "random") if team_policy is None else (team_policy[1](env.config), team_policy[0])
    t = time.perf_counter()
    obs, _ = env.reset(seed=a.seed)
    if policy is not None:
        policy.reset(seed=a.seed)
    else:
        for agent in env.possible_agents:
            env.action_space(agent).seed(a.seed + env.possible_agents.index(agent))
    episode = None
    while env.agents:
        if policy is not None:
            actions = policy.act(obs)
        else:
            actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        obs, _, _, _, infos = env.step(actions)
        episode = next((i["episode"] for i in infos.values() if "episode" in i), episode)
    wall = time.perf_counter() - t
    stats = {k: v for k, v in (episode or env.episode_stats()).items() if k not in ("r", "l")}
    print(f"{a.scenario}, seed {a.seed}, policy {name}: {stats['steps']} steps in {wall:.1f} s")
    print(json.dumps(stats, indent=1))
    if no_frame:
        print(f"no frame saved: {no_frame}")
        return 0
    frame = env.render()
    env.close()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image

    matplotlib.image.imsave(out, frame)
    print(f"last frame -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
