"""Paper-style figure of one episode at its stages (Figs. 3-6), optionally a GIF.

    auv-hunt render --scenario two_targets --policy ipf --seed 0 --out results/fig5.png   # = the line below
    python scripts/render_episode.py --scenario two_targets --policy ipf --seed 0 --out results/fig5.png
    python scripts/render_episode.py --scenario breakdown --policy ipf --out fig6.png --gif fig6.gif
    python scripts/render_episode.py --scenario comparison --policy ipf \
        --targets ppo:models/ppo_targets_comparison.zip --out ipf_vs_learned.png --gif ipf_vs_learned.gif
    python scripts/render_episode.py --scenario cur1_open50 --policy ppo:models/NAME.zip --out a.png

Any scenario (the paper's or a training one) with any policy, learned ones included (NAME:PATH); `--targets`
drives the targets with a team policy instead of the built-in escape.

Panels: initial state, search at the first detection (or mid-episode), each breakdown,
each capture before the last, final trajectories with capture (stars) and breakdown (x)
markers. Files are written atomically. `main(argv)` is scripts/render_episode.py and `auv-hunt render`.
"""

from __future__ import annotations

import argparse
import io
import os

import numpy as np

__all__ = ["parse", "write_gif", "main"]


def parse(argv, prog: str = "render_episode.py"):
    import auv_hunt_env
    from baselines.bench import parse_overrides, parse_policies

    p = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="two_targets")
    p.add_argument("--policy", default="ipf", help="NAME or NAME:PATH")
    p.add_argument("--targets", default=None, help="NAME[:PATH]: a team policy drives the targets (default built-in)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, type=os.path.expanduser, help="output PNG")
    p.add_argument("--gif", default=None, type=os.path.expanduser, help="also write an animation to this GIF")
    p.add_argument("--every", type=int, default=20, help="GIF: one frame every N control steps (default 20)")
    p.add_argument("--max-frames", type=int, default=120, help="GIF: at most this many frames (default 120)")
    p.add_argument("--size", type=int, default=320, help="GIF: frame side in pixels (default 320)")
    p.add_argument("--max-cycles", type=int, default=None)
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    a = p.parse_args(argv)
    names = sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS)
    if a.scenario not in names:
        raise ValueError(f"--scenario must be one of {names}, got {a.scenario!r}")
    for opt, v, lo in (("--seed", a.seed, 0), ("--every", a.every, 1), ("--max-frames", a.max_frames, 2),
                       ("--size", a.size, 64), ("--max-cycles", a.max_cycles, 1)):
        if v is not None and v < lo:
            raise ValueError(f"{opt} must be an integer >= {lo}, got {v}")
    overrides = parse_overrides(a.set)
    if a.max_cycles is not None:
        overrides["max_cycles"] = a.max_cycles
    try:
        auv_hunt_env.make_scenario(a.scenario, **overrides)
    except ValueError as e:
        raise ValueError(f"--set/--max-cycles: {e}") from None
    specs = parse_policies(a.policy)
    if len(specs) != 1:
        raise ValueError(f"--policy must name one policy, got {a.policy!r}")
    a.targets_spec = None
    if a.targets is not None:
        t = parse_policies(a.targets)
        if len(t) != 1:
            raise ValueError(f"--targets must name one policy, got {a.targets!r}")
        a.targets_spec = t[0]
    return a, specs[0], overrides


def write_gif(frames: list[np.ndarray], path: str, size: int, max_frames: int, fps: float = 12.0) -> None:
    from PIL import Image

    from baselines.bench import atomic

    if len(frames) > max_frames:
        idx = np.unique(np.linspace(0, len(frames) - 1, max_frames).round().astype(int))
        frames = [frames[i] for i in idx]
    imgs = []
    for f in frames:
        im = Image.fromarray(np.ascontiguousarray(f[..., :3]).astype(np.uint8))
        im.thumbnail((size, size))
        imgs.append(im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64))
    buf = io.BytesIO()
    imgs[0].save(buf, format="GIF", save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0,
                 optimize=True)
    atomic.write_bytes(path, buf.getvalue())


def shown_label(spec) -> str:
    """A policy's label for a figure title: its name upper-cased (IPF, PPO), parameters and model file as given."""
    return spec.name.upper() + spec.label[len(spec.name):] if spec.label.startswith(spec.name) else spec.label


def main(argv=None, prog: str = "render_episode.py") -> dict:
    from baselines.bench import figures, record_episode

    a, spec, overrides = parse(argv, prog)
    ep = record_episode(a.scenario, spec, a.seed, overrides, gif_every=a.every if a.gif else None,
                        targets=a.targets_spec)
    st = ep["record"]
    vs = f" vs targets {shown_label(a.targets_spec)}" if a.targets_spec is not None else ""
    title = (f"{a.scenario}, {shown_label(spec)}{vs}, seed {a.seed}: "
             f"{'success' if st['success'] else 'failure'} at {st['hunting_time_s']:.0f} s, "
             f"path {st['total_path_length_m']:.0f} m")
    figures.stages_figure(ep["stages"], ep["events"], ep["dt"], a.out, title=title)
    print(f"{title}\nwrote {a.out} ({len(ep['stages'])} panels)")
    if a.gif:
        write_gif(ep["frames"], a.gif, a.size, a.max_frames)
        print(f"wrote {a.gif} ({min(len(ep['frames']), a.max_frames)} frames)")
    return ep

