"""Flat, normalised observations: their layout, the pursuers' encoder and its decoder.

Every agent of a team has the same layout (parameter sharing needs it).
Normalisation: positions `p / (size/2) - 1`, relative positions `d / size`,
velocities `v / vel_scale` (clipped to [-1, 1]), sonar `distance / range`,
ages and time `t / time_limit`. `ObservationLayout.physical` undoes it.

The tables' columns are named once (`TARGET_COLUMNS`, `TEAMMATE_COLUMNS`, and the column indices below): the
encoder kernel `fill_pursuers` and the decoder kernel behind `decode_pursuers` (what the scripted teams act on)
both index by these names.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from .config import HuntConfig
from .jit import falses, helper, njit, zeros2
from .structs import KernelData, bundle

__all__ = ["ObservationLayout", "ObservationFill", "TARGET_COLUMNS", "TEAMMATE_COLUMNS", "PURSUER_COLUMNS",
           "N_TARGET_COLUMNS", "N_TEAMMATE_COLUMNS", "target_observations", "fill_pursuers", "decode_pursuers"]

TARGET_COLUMNS = ("found", "caught", "dx", "dy", "vx", "vy", "age")  # pursuers' view of each target
TEAMMATE_COLUMNS = ("working", "dx", "dy", "vx", "vy")  # pursuers' view of each other AUV
PURSUER_COLUMNS = ("sensed", "dx", "dy", "vx", "vy")  # targets' view of each AUV

# column indices of the unpadded tables (module constants: numba compiles them in as literals)
T_FOUND, T_CAUGHT, T_DX, T_DY, T_VX, T_VY, T_AGE = (TARGET_COLUMNS.index(c) for c in
                                                    ("found", "caught", "dx", "dy", "vx", "vy", "age"))
M_WORKING, M_DX, M_DY, M_VX, M_VY = (TEAMMATE_COLUMNS.index(c) for c in ("working", "dx", "dy", "vx", "vy"))
N_TARGET_COLUMNS, N_TEAMMATE_COLUMNS = len(TARGET_COLUMNS), len(TEAMMATE_COLUMNS)

_BOUNDS = {  # column -> (low, high)
    "found": (0, 1), "caught": (0, 1), "working": (0, 1), "sensed": (0, 1), "age": (0, 1), "present": (0, 1),
    "dx": (-1, 1), "dy": (-1, 1), "vx": (-1, 1), "vy": (-1, 1),
}


class ObservationFill(KernelData):
    """The pursuers' layout for `fill_pursuers`: inverse scales of positions (`inv_size`), velocities
    (`inv_vs`), sonar (`inv_range`) and times (`inv_tl`), the start of each part (`o_sonar`, `o_targets`,
    `o_mates`, `o_explored`, `o_time`) and the bounds `low`, `high` (size,) float32."""

    FIELDS = ("inv_size", "inv_vs", "inv_range", "inv_tl", "o_sonar", "o_targets", "o_mates", "o_explored", "o_time",
              "low", "high")


make_observation_fill = bundle(ObservationFill)


class ObservationLayout:
    """Named slices of one team's flat observation vector.

    `parts` maps name -> (slice, shape); `decode(obs)` returns name -> array
    of that shape (a batch of observations keeps its leading axes).
    """

    def __init__(self, team: str, cfg: HuntConfig):
        if team not in ("pursuers", "targets"):
            raise ValueError(f"team must be 'pursuers' or 'targets', got {team!r}")
        self.team = team
        self.size_m = cfg.area_size
        self.vel_scale = 2.0 * cfg.max_body_speed
        self.time_limit = cfg.time_limit
        self.sonar_range = cfg.sensing_range  # targets sense obstacles like an AUV
        self.map_cells = cfg.map_cells
        self.n_auvs, self.n_targets = cfg.n_auvs, cfg.n_targets  # the real team sizes (padding aside)
        pad_a, pad_t = cfg.obs_max_auvs is not None, cfg.obs_max_targets is not None
        self.padded = pad_a or pad_t
        max_a = cfg.obs_max_auvs if pad_a else cfg.n_auvs
        max_t = cfg.obs_max_targets if pad_t else cfg.n_targets
        self.max_auvs, self.max_targets = max_a, max_t
        present = ("present",)
        # table name -> (columns, real rows); a padded table has max rows, the last column flags real rows
        if team == "pursuers":
            self.columns = {"targets": TARGET_COLUMNS + present * pad_t,
                            "teammates": TEAMMATE_COLUMNS + present * pad_a}
            self._real_rows = {"targets": cfg.n_targets, "teammates": cfg.n_auvs - 1}
        else:
            self.columns = {"pursuers": PURSUER_COLUMNS + present * pad_a}
            self._real_rows = {"pursuers": cfg.n_auvs}
        parts: list[tuple[str, tuple[int, ...], tuple]] = [
            ("position", (2,), (-1, 1)),
            ("velocity", (2,), (-1, 1)),
            ("sonar", (cfg.n_rays,), (0, 1)),
        ]
        if team == "pursuers":
            parts += [
                ("targets", (max_t, len(self.columns["targets"])), self.columns["targets"]),
                ("teammates", (max_a - 1, len(self.columns["teammates"])), self.columns["teammates"]),
                ("explored", (cfg.map_cells, cfg.map_cells), (0, 1)),
            ]
        else:
            parts += [("pursuers", (max_a, len(self.columns["pursuers"])), self.columns["pursuers"])]
        parts.append(("time", (1,), (0, 1)))
        self.parts: dict[str, tuple[slice, tuple[int, ...]]] = {}
        lows, highs, start = [], [], 0
        for name, shape, bounds in parts:
            n = int(np.prod(shape))
            self.parts[name] = (slice(start, start + n), shape)
            start += n
            if isinstance(bounds[0], str):  # per-column bounds of a table
                lo = np.tile([_BOUNDS[c][0] for c in bounds], shape[0])
                hi = np.tile([_BOUNDS[c][1] for c in bounds], shape[0])
            else:
                lo, hi = np.full(n, bounds[0]), np.full(n, bounds[1])
            lows.append(lo)
            highs.append(hi)
        self.size = start
        self.low = np.concatenate(lows).astype(np.float32)
        self.high = np.concatenate(highs).astype(np.float32)
        # the unpadded layout the env's kernels fill, and where its entries go in this one
        self.base = ObservationLayout(team, cfg.replace(obs_max_auvs=None, obs_max_targets=None)) \
            if self.padded else self
        self._src = self._dst = self._present = None
        if self.padded:
            self._build_pad_map()
        self._decode_args: tuple | None = None

    def _build_pad_map(self) -> None:
        src, dst, present = [], [], []
        for name, (s, shape) in self.base.parts.items():
            d, dshape = self.parts[name]
            if name not in self.columns:
                src.append(np.arange(s.start, s.stop))
                dst.append(np.arange(d.start, d.stop))
                continue
            rows, cols = shape
            width = dshape[1]
            for r in range(rows):
                src.append(s.start + r * cols + np.arange(cols))
                dst.append(d.start + r * width + np.arange(cols))
                if width > cols:
                    present.append(d.start + r * width + cols)
        self._src, self._dst = np.concatenate(src), np.concatenate(dst)
        self._present = np.array(present, np.intp)

    def pad(self, obs: np.ndarray) -> np.ndarray:
        """Observations of the unpadded layout `base` (..., base.size) in this layout (..., size) float32:
        real rows copied, `present` = 1 on real rows, padding rows all zeros (identity when unpadded)."""
        obs = np.asarray(obs, np.float32)
        if not self.padded:
            return obs
        if obs.shape[-1] != self.base.size:
            raise ValueError(f"observations: expected {self.base.size} floats (unpadded layout), got {obs.shape[-1]}")
        out = np.zeros(obs.shape[:-1] + (self.size,), np.float32)
        out[..., self._dst] = obs[..., self._src]
        out[..., self._present] = 1.0
        return out

    def fill_data(self) -> ObservationFill:
        """What `fill_pursuers` reads of this (pursuers') layout: the scales and the parts' offsets."""
        return ObservationFill.from_values(self.fill_fields())

    def fill_fields(self) -> tuple:
        """`fill_data`'s fields (`ObservationFill.values`)."""
        if self.padded:
            raise ValueError("a padded layout is filled through its `base` layout and `pad`")
        if self.team != "pursuers":
            raise ValueError("only the pursuers' observations are filled by a kernel")
        start = {name: s.start for name, (s, _) in self.parts.items()}
        return ObservationFill.values(
            inv_size=1.0 / self.size_m, inv_vs=1.0 / self.vel_scale, inv_range=1.0 / self.sonar_range,
            inv_tl=1.0 / self.time_limit, o_sonar=start["sonar"], o_targets=start["targets"],
            o_mates=start["teammates"], o_explored=start["explored"], o_time=start["time"], low=self.low,
            high=self.high)

    def decode_args(self) -> tuple[tuple[int, ...], tuple[float, ...]]:
        """What `decode_pursuers`' kernel reads of this (pursuers') layout: the offsets of position, velocity,
        sonar, targets, teammates, explored and time, the counts n_rays, real targets, target and teammate
        table widths, map cells; and the scales (as in `physical`)."""
        if self._decode_args is None:
            if self.team != "pursuers":
                raise ValueError("decode_pursuers decodes the pursuers' observations")
            pt = self.parts
            off = tuple(pt[k][0].start for k in ("position", "velocity", "sonar", "targets", "teammates", "explored",
                                                 "time"))
            counts = (pt["sonar"][1][0], self.n_targets, pt["targets"][1][1], pt["teammates"][1][1],
                      pt["explored"][1][0])
            scales = (self.size_m / 2, self.vel_scale, self.sonar_range, self.size_m, self.time_limit)
            self._decode_args = (off + counts, scales)
        return self._decode_args

    def space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Named views of `obs` (..., size), each reshaped to (..., *shape)."""
        obs = np.asarray(obs)
        lead = obs.shape[:-1]
        return {name: obs[..., s].reshape(lead + shape) for name, (s, shape) in self.parts.items()}

    def physical(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Decode and undo the normalisation: metres, m/s, seconds.

        Tables (`targets`, `teammates`, `pursuers`) become dicts of columns (a padded layout's tables have
        `obs_max_*` rows and a `present` column, 1 on real rows);
        `dx, dy` stay relative to the observing agent.
        """
        d = self.decode(np.asarray(obs, dtype=np.float64))
        half = self.size_m / 2
        out: dict[str, object] = {
            "position": (d["position"] + 1.0) * half,
            "velocity": d["velocity"] * self.vel_scale,
            "sonar": d["sonar"] * self.sonar_range,
            "time": d["time"][..., 0] * self.time_limit,
        }
        for name, cols in self.columns.items():
            if name not in d:
                continue
            t = d[name]
            col = {c: t[..., k] for k, c in enumerate(cols)}
            for c in ("dx", "dy"):
                col[c] = col[c] * self.size_m
            for c in ("vx", "vy"):
                col[c] = col[c] * self.vel_scale
            if "age" in col:
                col["age"] = col["age"] * self.time_limit
            out[name] = col
        if "explored" in d:
            out["explored"] = d["explored"]
        return out


def target_observations(layout: ObservationLayout, cfg: HuntConfig, world, rays: np.ndarray, rel: np.ndarray,
                        d2: np.ndarray) -> np.ndarray:
    """Every target's observation (T, size) float32 (`layout` of team "targets"): own state, its sonar
    `rays` (T, R) m, and the working AUVs within `target_sensing_range` (`rel` (T, A, 2) target minus
    AUV, `d2` (T, A) squared distances, as `perception.Perception` keeps them); clipped to the bounds
    (and padded when `layout` is)."""
    w, lay = world, layout.base
    size, vs = cfg.area_size, lay.vel_scale
    out = np.empty((cfg.n_targets, lay.size), np.float32)
    part = lay.parts
    out[:, part["position"][0]] = w.target_pos * (2.0 / size) - 1.0
    out[:, part["velocity"][0]] = w.target_vel * (1.0 / vs)
    out[:, part["sonar"][0]] = rays * (1.0 / cfg.sensing_range)
    sensed = ((d2 <= cfg.target_sensing_range ** 2) & w.auv_working[None]).astype(float)
    tab = np.empty((cfg.n_targets, cfg.n_auvs, 5))
    tab[:, :, 0] = sensed
    tab[:, :, 1:3] = -rel * (sensed[..., None] / size)  # AUV minus target
    tab[:, :, 3:5] = w.auv_vel[None] * (sensed[..., None] / vs)
    out[:, part["pursuers"][0]] = tab.reshape(cfg.n_targets, -1)
    out[:, part["time"][0]] = w.time / cfg.time_limit
    np.maximum(out, lay.low, out=out)
    np.minimum(out, lay.high, out=out)
    return layout.pad(out) if layout.padded else out


@helper
def fill_pursuers(out, fill, pos, vel, working, rays, knowledge, free, caught, coarse, groups, time, time_frac,
                  limits):
    """Every AUV's observation into `out` (A, size) float32 as `fill` (`ObservationFill`) lays it out:
    own state and sonar, what it knows of the targets (`knowledge`, a `sensing.KnowledgeData`; a target
    reads as caught unless it is `free` and not `caught` this step), teammates in its communication group
    (others read as zeros), the coarse map it sees (`coarse`, one row per AUV or one shared row) and the
    time; clipped to the bounds. `limits` (`limits.LimitsData`, or None when every limit is off: that code
    is then not compiled): sonar and teammate position noise, teammates as they were `delay` steps ago."""
    inv_size, inv_vs, inv_range, inv_tl = fill.inv_size, fill.inv_vs, fill.inv_range, fill.inv_tl
    o_sonar, o_targets, o_mates = fill.o_sonar, fill.o_targets, fill.o_mates
    o_explored, o_time, low, high = fill.o_explored, fill.o_time, fill.low, fill.high
    known, kpos, kvel, seen_at = knowledge.known, knowledge.pos, knowledge.vel, knowledge.seen_at
    n, n_rays, n_targets = pos.shape[0], rays.shape[1], free.shape[0]
    for i in range(n):
        row = out[i]
        px, py = pos[i, 0] * inv_size, pos[i, 1] * inv_size
        row[0], row[1] = px * 2.0 - 1.0, py * 2.0 - 1.0
        row[2], row[3] = vel[i, 0] * inv_vs, vel[i, 1] * inv_vs
        for r in range(n_rays):
            if limits is not None and limits.sonar_on:
                row[o_sonar + r] = min(max(rays[i, r] + limits.sonar_noise[i, r], 0.0), 1.0 / inv_range) * inv_range
            else:
                row[o_sonar + r] = rays[i, r] * inv_range
        for j in range(n_targets):
            c = o_targets + N_TARGET_COLUMNS * j
            if known[i, j]:
                row[c + T_FOUND], row[c + T_CAUGHT] = 1.0, 1.0 if caught[j] or not free[j] else 0.0
                row[c + T_DX], row[c + T_DY] = kpos[i, j, 0] * inv_size - px, kpos[i, j, 1] * inv_size - py
                row[c + T_VX], row[c + T_VY] = kvel[i, j, 0] * inv_vs, kvel[i, j, 1] * inv_vs
                row[c + T_AGE] = (time - seen_at[i, j]) * inv_tl
            else:
                for m in range(N_TARGET_COLUMNS):
                    row[c + m] = 0.0
        c = o_mates
        m_pos, m_vel, m_working = pos, vel, working
        if limits is not None and limits.delay > 0 and limits.filled[0]:
            h = limits.head[0]
            m_pos, m_vel, m_working = limits.hist_pos[h], limits.hist_vel[h], limits.hist_working[h]
        for k in range(n):
            if k == i:
                continue
            if groups[k] == groups[i]:
                row[c + M_WORKING] = 1.0 if m_working[k] else 0.0
                kx, ky = m_pos[k, 0], m_pos[k, 1]
                if limits is not None and limits.noisy:
                    kx, ky = kx + limits.mate_noise[i, k, 0], ky + limits.mate_noise[i, k, 1]
                row[c + M_DX], row[c + M_DY] = kx * inv_size - px, ky * inv_size - py
                row[c + M_VX], row[c + M_VY] = m_vel[k, 0] * inv_vs, m_vel[k, 1] * inv_vs
            else:
                for m in range(N_TEAMMATE_COLUMNS):
                    row[c + m] = 0.0
            c += N_TEAMMATE_COLUMNS
        view = coarse[min(i, coarse.shape[0] - 1)]
        for m in range(view.shape[0]):
            row[o_explored + m] = view[m]
        row[o_time] = time_frac
        for m in range(row.shape[0]):
            row[m] = min(max(row[m], low[m]), high[m])


def decode_pursuers(layout: ObservationLayout, batch: np.ndarray, present: np.ndarray, n_auvs: int) -> tuple:
    """The inverse of `fill_pursuers` for a team: from the (P, size) float64 observations of the `present` AUVs
    (sorted indices) in `layout` (the pursuers', padded or not), in metres, m/s and seconds:
    (pos (A, 2), vel (A, 2), working (A,), sonar (P, n_rays), time, found (T,), caught (T,), t_pos (T, 2),
    t_vel (T, 2), t_age (T,), explored (m, m)). Teammates and targets are as the first observer sees them (its
    own status from the second observer's row); an AUV without an observation reads as broken; a target's
    position is its last known absolute one (zeros until found)."""
    cols, scales = layout.decode_args()
    return _decode_pursuers(batch, present, n_auvs, cols, *scales)


@njit
def _decode_pursuers(batch, present, n_auvs, cols, half, vel_scale, sonar_range, size_m, time_limit):
    """`decode_pursuers`' kernel; `cols` and the scales are `ObservationLayout.decode_args()`."""
    o_pos, o_vel, o_son, o_tg, o_tm, o_ex, o_t, n_rays, n_t, w_tg, w_tm, m = cols
    P = len(present)
    pos = zeros2(n_auvs)
    vel = zeros2(n_auvs)
    working = falses(n_auvs)
    own = np.empty((P, 2))
    for r in range(P):
        own[r, 0] = (batch[r, o_pos] + 1.0) * half
        own[r, 1] = (batch[r, o_pos + 1] + 1.0) * half
    i0 = present[0]
    k = 0
    for j in range(n_auvs):  # everyone as seen by the first observer
        if j == i0:
            continue
        c = o_tm + k * w_tm
        pos[j, 0] = own[0, 0] + batch[0, c + M_DX] * size_m
        pos[j, 1] = own[0, 1] + batch[0, c + M_DY] * size_m
        vel[j, 0] = batch[0, c + M_VX] * vel_scale
        vel[j, 1] = batch[0, c + M_VY] * vel_scale
        working[j] = batch[0, c + M_WORKING] > 0.5
        k += 1
    for r in range(P):
        i = present[r]
        pos[i, 0] = own[r, 0]
        pos[i, 1] = own[r, 1]
        vel[i, 0] = batch[r, o_vel] * vel_scale
        vel[i, 1] = batch[r, o_vel + 1] * vel_scale
    if P > 1:  # i0's own status from the second observer's column
        c = o_tm + (i0 if i0 < present[1] else i0 - 1) * w_tm
        working[i0] = batch[1, c + M_WORKING] > 0.5
    else:
        working[i0] = True
    is_present = falses(n_auvs)
    for r in range(P):
        is_present[present[r]] = True
    for j in range(n_auvs):  # a missing auv_j is broken
        working[j] = working[j] and is_present[j]
    sonar = np.empty((P, n_rays))
    for r in range(P):
        for q in range(n_rays):
            sonar[r, q] = batch[r, o_son + q] * sonar_range
    found = np.empty(n_t, np.bool_)
    caught = np.empty(n_t, np.bool_)
    t_pos = zeros2(n_t)
    t_vel = np.empty((n_t, 2))
    t_age = np.empty(n_t)
    for j in range(n_t):
        c = o_tg + j * w_tg
        found[j] = batch[0, c + T_FOUND] > 0.5
        caught[j] = batch[0, c + T_CAUGHT] > 0.5 and found[j]
        if found[j]:
            t_pos[j, 0] = batch[0, c + T_DX] * size_m + own[0, 0]
            t_pos[j, 1] = batch[0, c + T_DY] * size_m + own[0, 1]
        t_vel[j, 0] = batch[0, c + T_VX] * vel_scale
        t_vel[j, 1] = batch[0, c + T_VY] * vel_scale
        t_age[j] = batch[0, c + T_AGE] * time_limit
    explored = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            explored[a, b] = batch[0, o_ex + a * m + b]
    return pos, vel, working, sonar, batch[0, o_t] * time_limit, found, caught, t_pos, t_vel, t_age, explored
