"""`auv-hunt demo [--scenario one_target] [--seed 0] [--out auv_hunt_demo.png]`: the env's demo episode
(`python -m auv_hunt_env`) played by the paper's IPF controller instead of random actions."""

from __future__ import annotations

from auv_hunt_env.__main__ import main as env_demo

from .. import make

__all__ = ["main"]


def main(argv: list[str] | None = None, prog: str = "auv-hunt demo") -> int:
    return env_demo(argv, prog=prog, team_policy=("ipf", lambda config: make("ipf", config=config)),
                    description=__doc__)
