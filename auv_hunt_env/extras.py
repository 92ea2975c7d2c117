"""Optional dependencies: the pip extras and `require`, which imports one or says which extra to install.

The core install (`pip install auv-hunt-env`) holds the environment and the scripted controllers (numpy,
gymnasium, pettingzoo, pymunk, numba). The rest is imported only where used:

    render   pygame-ce                        env.render(), scripts/render_episode.py --gif
    bench    scipy, matplotlib, tqdm          scripts/benchmark.py, the figures, render_episode.py
    train    stable-baselines3, torch, tensorboard, tqdm   baselines.learn.sb3, scripts/train.py
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

__all__ = ["EXTRAS", "MissingExtraError", "require", "require_installed"]

# import name -> (pip distribution, extra)
EXTRAS: dict[str, tuple[str, str]] = {
    "pygame": ("pygame-ce", "render"),
    "scipy": ("scipy", "bench"),
    "matplotlib": ("matplotlib", "bench"),
    "tqdm": ("tqdm", "bench"),
    "stable_baselines3": ("stable-baselines3", "train"),
    "torch": ("torch", "train"),
    "tensorboard": ("tensorboard", "train"),
}


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the `pip install` that adds it."""


def require(module: str, purpose: str, extra: str | None = None) -> ModuleType:
    """Import `module` (e.g. "scipy.stats"), or raise `MissingExtraError` with a one-line message such as
    'rendering needs pygame-ce: pip install "auv-hunt-env[render]"'. `purpose` names the job ("rendering")."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        root = module.partition(".")[0]
        dist, default_extra = EXTRAS.get(root, (root, "dev"))
        err = MissingExtraError(f'{purpose} needs {dist}: pip install "auv-hunt-env[{extra or default_extra}]"',
                                name=root)
        if isinstance(e, ModuleNotFoundError) and e.name == root:
            raise err from None  # simply not installed: the one line says it all
        raise err from e  # installed but broken: keep the cause


def require_installed(modules: tuple[str, ...], purpose: str, extra: str | None = None) -> None:
    """`require` for each top-level module of `modules` without importing it (`importlib.util.find_spec`):
    a quick check before a long job that will import them later."""
    for module in modules:
        try:
            found = importlib.util.find_spec(module) is not None
        except ImportError:
            found = False
        if not found:
            dist, default_extra = EXTRAS.get(module, (module, "dev"))
            raise MissingExtraError(f'{purpose} needs {dist}: pip install "auv-hunt-env[{extra or default_extra}]"',
                                    name=module)
