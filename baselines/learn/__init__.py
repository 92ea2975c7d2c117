"""Learning: one adapter per RL library, each importing its library only when used.

    sb3/       Stable-Baselines3: vector env, learned team policy, training, imitation, curriculum
    rllib/     Ray RLlib: `training` (env, metrics, PPO config, export; Ray) and `policy` (the export; torch only)
    torchrl.py TorchRL: `FlatEpisodeInfos`, the flat infos its `PettingZooWrapper` needs
    spaces.py  `team_spaces`: the spaces a model must fit (every adapter checks against it)
    train.py   the SB3 command line (`scripts/train.py`, `auv-hunt train`)
"""
