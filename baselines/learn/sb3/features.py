"""An egocentric feature extractor for the pursuers' policy network: geometry computed from the observation alone.

The env's observation is the problem as posed (positions normalised by the area, an explored map in world
cells); an MLP on it has to learn metric geometry from scratch: a 5 m capture ring is 0.04 of the input range,
"the nearest unexplored cell" is an argmin over 144 inputs, "am I among the four nearest AUVs to this target"
is a comparison across rows. `HuntFeatures` computes such quantities in the network's first layer, with no
learned parameters and nothing the observation does not hold:

- own velocity, sonar, time and position (as observed); per ray the closeness `exp(-r / 2 m)` of what it
  hits, the repulsion vectors `sum_k exp(-r_k / s) (-ray_k)` at 2 and 5 m, the nearest hit's closeness and
  direction (a contact is at 0.5 m, 0.033 of the raw sonar input);
- per target: found / caught / active flags, age, velocity, the offset in metres (clipped at 30 m), its unit
  vector and distance; how many teammates are nearer to it than this AUV, how many are within 10 m, the mean
  bearing of the teammates around it and this AUV's own bearing from it;
- per teammate, nearest first: present, velocity, offset, unit vector, distance, closeness `exp(-d / 3 m)`,
  and its offset to each target;
- explored map: the direction to unexplored area at three scales (10, 30, 80 m), the nearest unexplored
  cell, and the same for the cells nearer to this AUV than to any teammate (its Voronoi share).

Everything is a fixed function of the observation (tested against the layout); the policy still learns what
to do with it. Rebuilt by the safe loader from `HuntFeatures.json_kwargs` (plain numbers).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from auv_hunt_env import HuntConfig, ObservationLayout

__all__ = ["HuntFeatures", "layout_kwargs", "policy_kwargs", "FEATURE_EXTRACTORS"]

_SCALES_M = (10.0, 30.0, 80.0)
_CLIP_M = 30.0
_FAR_M = 60.0
_UNEXPLORED = 0.25  # a cell counts as unexplored below 75 % explored


def layout_kwargs(cfg: HuntConfig) -> dict[str, Any]:
    """`HuntFeatures`'s keyword arguments for the pursuers of `cfg` (plain numbers, json-safe)."""
    lay = ObservationLayout("pursuers", cfg)
    return {"area_size": float(cfg.area_size), "sonar_range": float(cfg.sensing_range), "n_rays": int(cfg.n_rays),
            "max_targets": int(lay.max_targets), "max_auvs": int(lay.max_auvs), "map_cells": int(cfg.map_cells),
            "padded": bool(lay.padded)}


def policy_kwargs(cfg: HuntConfig) -> dict[str, Any]:
    """The SB3 `policy_kwargs` that put `HuntFeatures` for the pursuers of `cfg` in front of the MLP."""
    return {"features_extractor_class": HuntFeatures, "features_extractor_kwargs": layout_kwargs(cfg)}


def _unit(v: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    return v / (d.unsqueeze(-1) + 1e-6)


def _clip(v: torch.Tensor, scale: float) -> torch.Tensor:
    return torch.clamp(v / scale, -1.0, 1.0)


def _far(d: torch.Tensor) -> torch.Tensor:
    return torch.clamp(d / _FAR_M, 0, 1)


class HuntFeatures(BaseFeaturesExtractor):
    """Egocentric geometry of a pursuer's observation (see the module docstring); `features_dim` outputs."""

    json_name = "hunt_features"
    JSON_TYPES = {"area_size": float, "sonar_range": float, "n_rays": int, "max_targets": int, "max_auvs": int,
                  "map_cells": int, "padded": bool}

    def __init__(self, observation_space: spaces.Box, area_size: float, sonar_range: float, n_rays: int,
                 max_targets: int, max_auvs: int, map_cells: int, padded: bool):
        self._json = dict(area_size=float(area_size), sonar_range=float(sonar_range), n_rays=n_rays,
                          max_targets=max_targets, max_auvs=max_auvs, map_cells=map_cells, padded=padded)
        self.size, self.sonar_range, self.n_rays, self.cells = float(area_size), float(sonar_range), n_rays, map_cells
        self.n_t, self.n_m, self.padded = max_targets, max_auvs - 1, padded
        self.t_width, self.m_width = 7 + padded, 5 + padded  # the `present` column of a padded table
        self.o_targets = 4 + n_rays
        self.o_mates = self.o_targets + max_targets * self.t_width
        self.o_map = self.o_mates + self.n_m * self.m_width
        self.o_time = self.o_map + map_cells * map_cells
        if observation_space.shape != (self.o_time + 1,):
            raise ValueError(f"observation_space: HuntFeatures({area_size=}, {n_rays=}, {max_targets=}, {max_auvs=}, "
                             f"{map_cells=}, {padded=}) expects {self.o_time + 1} floats, got "
                             f"{observation_space.shape}")
        own = 5 + 2 * n_rays + 7
        dim = own + self.n_t * 17 + self.n_m * (10 + 3 * self.n_t) + 2 * (4 * len(_SCALES_M) + 3) + 1
        super().__init__(observation_space, features_dim=dim)
        angle = torch.arange(n_rays) * (2 * np.pi / n_rays)
        self.register_buffer("rays", torch.stack([torch.cos(angle), torch.sin(angle)], -1).float(), persistent=False)
        ix = (torch.arange(map_cells * map_cells) % map_cells).float()
        iy = (torch.arange(map_cells * map_cells) // map_cells).float()  # explored is [iy, ix]
        self.register_buffer("centres", torch.stack([ix + 0.5, iy + 0.5], -1) * (self.size / map_cells),
                             persistent=False)

    def json_kwargs(self) -> dict[str, Any]:
        """The keyword arguments it was built with (plain numbers; the model json's `features_extractor`)."""
        return dict(self._json)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        b = obs.shape[0]
        sonar = obs[:, 4:4 + self.n_rays]
        own = [obs[:, 0:4], sonar, obs[:, self.o_time:self.o_time + 1], self._sonar(sonar * self.sonar_range)]
        tgt = obs[:, self.o_targets:self.o_mates].reshape(b, self.n_t, self.t_width)
        mates = obs[:, self.o_mates:self.o_map].reshape(b, self.n_m, self.m_width)
        t_rel = tgt[..., 2:4] * self.size
        active = tgt[..., 0] * (1.0 - tgt[..., 1]) * (tgt[..., 7] if self.padded else 1.0)  # found, free
        m_valid = mates[..., 0] * (mates[..., 5] if self.padded else 1.0)
        m_rel = mates[..., 1:3] * self.size
        order = torch.argsort(torch.where(m_valid > 0, m_rel.norm(dim=-1), 1e9), dim=1)  # nearest first
        pairs = order[..., None].expand(-1, -1, 2)
        m_valid, m_rel = torch.gather(m_valid, 1, order), torch.gather(m_rel, 1, pairs)
        m_vel = torch.gather(mates[..., 3:5], 1, pairs)
        # teammate k's offset to target j (target minus teammate), (B, T, M, 2)
        mt = (t_rel[:, :, None, :] - m_rel[:, None, :, :]) * (active[:, :, None, None] * m_valid[:, None, :, None])
        m_d, mt_d = m_rel.norm(dim=-1), mt.norm(dim=-1)
        targets = self._targets(tgt, t_rel, active, mt, mt_d, m_valid)
        teammates = torch.cat([m_valid[..., None], m_vel, _clip(m_rel, _CLIP_M), _unit(m_rel, m_d),
                               _far(m_d)[..., None], torch.exp(-m_d / 3.0)[..., None],
                               torch.exp(-m_d / 10.0)[..., None],
                               _clip(mt.permute(0, 2, 1, 3), _CLIP_M).reshape(b, self.n_m, -1),
                               _far(mt_d.permute(0, 2, 1))], -1) * m_valid[..., None]
        pos_m = (obs[:, 0:2] + 1.0) * (self.size / 2)
        return torch.cat(own + [targets.reshape(b, -1), teammates.reshape(b, -1),
                                self._map(obs, pos_m, m_rel, m_valid)], -1)

    @staticmethod
    def _targets(tgt: torch.Tensor, t_rel: torch.Tensor, active: torch.Tensor, mt: torch.Tensor, mt_d: torch.Tensor,
                 m_valid: torch.Tensor) -> torch.Tensor:
        """(B, T, 17): flags, age, velocity, offset, and the teammates around each active target (`mt`: the
        teammates' offsets to the targets, (B, T, M, 2), `mt_d` their norms)."""
        t_d = t_rel.norm(dim=-1)
        pair = active[:, :, None] * m_valid[:, None, :]
        nearer = (pair * torch.sigmoid(t_d[:, :, None] - mt_d)).sum(-1)  # soft count, 1 m transition
        within = (pair * torch.sigmoid(10.0 - mt_d)).sum(-1)
        w = pair * torch.exp(-mt_d / 15.0)
        crowd = (-_unit(mt, mt_d) * w[..., None]).sum(2) / (w.sum(-1, keepdim=True) + 1e-6)
        on = active[..., None]
        geometry = torch.cat([on, tgt[..., 6:7], tgt[..., 4:6], _clip(t_rel, _CLIP_M), _unit(t_rel, t_d),
                              _far(t_d)[..., None], (nearer / 4.0)[..., None], (within / 4.0)[..., None], crowd,
                              -_unit(t_rel, t_d) * on], -1)
        return torch.cat([tgt[..., 0:2], geometry * on], -1)

    def _sonar(self, ray_m: torch.Tensor) -> torch.Tensor:
        near = torch.exp(-ray_m / 2.0)
        push = [-(torch.exp(-ray_m / s)[..., None] * self.rays).sum(1) for s in (2.0, 5.0)]
        closest, k = ray_m.min(-1)
        return torch.cat([near, *push, torch.exp(-closest)[:, None], self.rays[k]], -1)

    def _map(self, obs: torch.Tensor, pos_m: torch.Tensor, m_rel: torch.Tensor, m_valid: torch.Tensor) -> torch.Tensor:
        unexplored = 1.0 - obs[:, self.o_map:self.o_time]  # (B, C) fraction not yet explored
        rel = self.centres[None] - pos_m[:, None, :]  # (B, C, 2)
        d = rel.norm(dim=-1)
        # cells nearer to this AUV than to any teammate
        to_mates = (rel[:, None] - m_rel[:, :, None]).norm(dim=-1)  # (B, M, C)
        to_mates = torch.where(m_valid[..., None] > 0, to_mates, 1e9).amin(1)
        mine = (d <= to_mates).float()
        out = [unexplored.mean(-1, keepdim=True)]
        for share in (torch.ones_like(d), mine):
            u = unexplored * share
            for s in _SCALES_M:
                k = torch.exp(-d / s)
                wu = u * k
                out += [(_unit(rel, d) * wu[..., None]).sum(1) / (wu.sum(-1, keepdim=True) + 1e-6),
                        (wu.sum(-1) / (k.sum(-1) + 1e-6))[:, None], (wu.sum(-1) > 1e-6).float()[:, None]]
            open_cell = u > _UNEXPLORED
            idx = torch.where(open_cell, d, 1e9).argmin(-1)
            near = torch.gather(rel, 1, idx[:, None, None].expand(-1, 1, 2))[:, 0]
            near_d = near.norm(dim=-1)
            has = open_cell.any(-1).float()[:, None]
            out += [_unit(near, near_d) * has, torch.clamp(near_d[:, None] / self.size, 0, 1) * has]
        return torch.cat(out, -1)


FEATURE_EXTRACTORS = {"hunt_features": HuntFeatures}  # the names a model json may use
