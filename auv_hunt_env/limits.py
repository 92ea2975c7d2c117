"""Sensor and communication limits (all off by default): noise, detection probability, delayed sharing.

- `position_noise` (m): Gaussian noise on each sensed target position (drawn per AUV and sighting;
  the sighting is then shared as measured) and on each teammate's relative position in an
  observation (per observer and step). Velocities are not perturbed.
- `sonar_noise` (m): Gaussian noise on every AUV's sonar ranges, clipped to [0, `sensing_range`].
- `detection_prob`: chance that an AUV detects a target within `sensing_range` at a step.
- `share_delay` (s, rounded to whole control steps): what comes over the link is that old: the
  teammates' rows show their state then, and an AUV takes its group's target information as the
  members knew it then (its own sightings are immediate). The explored map is shared instantly.

`SensorLimits.draw(rng)` draws the step's noise and detections from the env's generator, only for
the fields that are not at their defaults, so default episodes use the generator exactly as before.
The kernels (`sensing.sense_targets`, `observation.fill_pursuers`) read the `LimitsData` bundle, or get None
when every limit is off (the default), so that their limit code is not even compiled.
"""

from __future__ import annotations

import numpy as np

from .config import HuntConfig
from .jit import njit
from .structs import KernelData, bundle

__all__ = ["SensorLimits", "LimitsData", "delay_steps", "remember"]


class LimitsData(KernelData):
    """`noisy` (position noise on), `target_noise` (A, T, 2) and `mate_noise` (A, A, 2) metres,
    `sonar_on`, `sonar_noise` (A, R) metres, `detect` (T, A) bool, `delay` steps, `head` (1,) int the
    ring slot holding the state `delay` steps ago, `filled` (1,) bool, and that ring of the AUVs'
    `hist_pos`, `hist_vel` (D, A, 2), `hist_working` (D, A) and knowledge `hist_known` (D, A, T),
    `hist_kpos`, `hist_kvel` (D, A, T, 2), `hist_seen` (D, A, T)."""

    FIELDS = ("noisy", "target_noise", "mate_noise", "sonar_on", "sonar_noise", "detect", "delay", "head", "filled",
              "hist_pos", "hist_vel", "hist_working", "hist_known", "hist_kpos", "hist_kvel", "hist_seen")


make_limits_data = bundle(LimitsData)


def delay_steps(cfg: HuntConfig) -> int:
    """`share_delay` in whole control steps."""
    return int(round(cfg.share_delay / cfg.dt))


class SensorLimits:
    """One episode's limits: the arrays the kernels read (`kernel_data`; None when every limit is off, so the
    kernels compile without their code), redrawn by `draw`."""

    def __init__(self, cfg: HuntConfig):
        a, t, r = cfg.n_auvs, cfg.n_targets, cfg.n_rays
        self.cfg = cfg
        self.noisy, self.sonar_on = cfg.position_noise > 0, cfg.sonar_noise > 0
        self.on = self.noisy or self.sonar_on or cfg.detection_prob < 1.0 or delay_steps(cfg) > 0  # any limit
        self.detect = np.ones((t, a), bool)
        self.target_noise, self.mate_noise = np.zeros((a, t, 2)), np.zeros((a, a, 2))
        self.sonar_noise = np.zeros((a, r))
        d = delay_steps(cfg)
        self.kernel_data = None if not self.on else LimitsData.build(
            noisy=self.noisy, target_noise=self.target_noise, mate_noise=self.mate_noise, sonar_on=self.sonar_on,
            sonar_noise=self.sonar_noise, detect=self.detect, delay=d, head=np.zeros(1, np.int64),
            filled=np.zeros(1, bool), hist_pos=np.zeros((d, a, 2)), hist_vel=np.zeros((d, a, 2)),
            hist_working=np.zeros((d, a), bool), hist_known=np.zeros((d, a, t), bool),
            hist_kpos=np.zeros((d, a, t, 2)), hist_kvel=np.zeros((d, a, t, 2)), hist_seen=np.zeros((d, a, t)))

    def draw(self, rng: np.random.Generator) -> None:
        """This step's detections and noise (only the limits that are on draw)."""
        c = self.cfg
        if c.detection_prob < 1.0:
            self.detect[:] = rng.random(self.detect.shape) < c.detection_prob
        if self.noisy:
            self.target_noise[:] = rng.normal(0.0, c.position_noise, self.target_noise.shape)
            self.mate_noise[:] = rng.normal(0.0, c.position_noise, self.mate_noise.shape)
        if self.sonar_on:
            self.sonar_noise[:] = rng.normal(0.0, c.sonar_noise, self.sonar_noise.shape)


@njit
def remember(limits, pos, vel, working, knowledge):
    """Store this step's AUV states and knowledge in the delay ring (the first call fills it all) and
    advance it, so the slot `head` holds the state `delay` steps back."""
    d = limits.delay
    if d == 0:
        return
    first = not limits.filled[0]
    for s in range(d):
        if first or s == limits.head[0]:
            limits.hist_pos[s] = pos
            limits.hist_vel[s] = vel
            limits.hist_working[s] = working
            limits.hist_known[s] = knowledge.known
            limits.hist_kpos[s] = knowledge.pos
            limits.hist_kvel[s] = knowledge.vel
            limits.hist_seen[s] = knowledge.seen_at
    limits.filled[0] = True
    limits.head[0] = (limits.head[0] + 1) % d
