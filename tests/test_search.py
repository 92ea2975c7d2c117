"""The drift-aware search of the current-aware IPF: particles carried by the estimated current."""

import numpy as np
import pytest

import auv_hunt_env
from auv_hunt_env import HuntConfig
from baselines.policies.scripted.search import RESAMPLE_BELOW, CurrentMap, DriftSearch

CFG = HuntConfig()  # 120 m area, 12 x 12 coarse map, sensing range 15 m, dt 0.5 s
NONE = np.zeros((0, 2))


def _search(n=4000, diffusion=0.0, threshold=0.3, weight=1.0, seed=0):
    return DriftSearch(CFG, n, diffusion, threshold, weight, seed)


def test_particles_drift_with_the_estimated_current_and_stop_at_the_wall():
    s = _search()
    start = s.pos.copy()
    cur = np.array([[0.1, 0.0]])
    for k in range(100):  # 50 s at 0.1 m/s: 5 m east, clipped at the east wall (target radius inside)
        s.update(NONE, np.array([[5.0, 5.0]]), cur, k * 0.5)
    want = np.c_[np.minimum(start[:, 0] + 100 * 0.1 * 0.5, 120.0 - CFG.target_radius), start[:, 1]]
    assert np.allclose(s.pos, want, atol=1e-9) and s.alive.all()
    assert (s.counts().reshape(12, 12)[:, -1] > s.counts().reshape(12, 12)[:, 0]).all()  # piled downstream


def test_no_estimate_yet_means_no_drift():
    s = _search()
    start = s.pos.copy()
    s.update(NONE, NONE, NONE, 0.0)
    assert (s.pos == start).all()


def test_sensed_particles_are_removed_and_the_rest_resampled():
    s = _search(n=2000)
    auv = np.array([[60.0, 60.0]])
    s.update(auv, NONE, NONE, 0.0)
    inside = np.hypot(*(s.pos - auv[0]).T) <= CFG.sensing_range
    assert not (s.alive & inside).any() and (~s.alive == inside).all()  # removed exactly within range
    # sweep most of the area: fewer than half alive -> drawn again from the survivors, all alive
    grid = np.array([[x, y] for x in np.arange(7.5, 100, 15.0) for y in np.arange(7.5, 120, 15.0)])
    s.update(grid, NONE, NONE, 1.0)
    assert s.alive.all() and len(s.pos) == 2000
    assert (s.pos[:, 0] > 95.0).mean() > 0.95  # the belief is where nobody looked (spread by a quarter cell)
    assert RESAMPLE_BELOW == 0.5


def test_candidates_and_costs_prefer_mass_and_the_downstream_side():
    s = _search(n=1440, threshold=0.3)
    s.pos[:] = [5.0, 5.0]  # every particle in cell 0 but 10 in cell 143 (the far corner)
    s.pos[:10] = [115.0, 115.0]
    assert np.flatnonzero(s.candidates()).tolist() == [0, 143]  # at least 0.3 x 1440 / 144 = 3 particles
    assert _search(n=14400, threshold=0.3).candidates().all()  # uniform start (100 a cell): every cell
    s.min_count = 20
    assert np.flatnonzero(s.candidates()).tolist() == [0]
    auv, speed = np.array([[60.0, 60.0]]), CFG.auv_speed
    s.pos[:] = np.repeat(s.centres, 10, axis=0)  # 10 particles in every cell: equal shares
    east, west = 6 * 12 + 8, 6 * 12 + 3  # cell centres (85, 65) and (35, 65): the same distance
    still = s.costs(auv, np.zeros((1, 2)), speed)[0]
    assert still[east] == pytest.approx(still[west])
    c = s.costs(auv, np.array([[0.1, 0.0]]), speed)[0]
    assert c[east] < still[east] < c[west]  # downstream is quicker to reach
    d = np.hypot(*(s.centres[east] - auv[0]))
    assert c[east] == pytest.approx((d / (speed * np.sqrt(1 - (0.1 * 5 / d / speed) ** 2) + 0.1 * 25 / d)
                                     + 10.0 / speed) * 144)
    assert np.isinf(s.costs(auv, np.array([[0.3, 0.0]]), speed)[0][west])  # upstream against 0.3 m/s: never
    s.pos[:10] = s.centres[west]  # cell 0's particles moved to the west cell: twice the share
    assert s.costs(auv, np.zeros((1, 2)), speed)[0][west] == pytest.approx(still[west] / 2)


def test_current_map_keeps_the_latest_estimate_per_cell_and_merges_the_newer():
    a, b = CurrentMap(CFG), CurrentMap(CFG)
    a.update(np.array([[5.0, 5.0], [115.0, 5.0]]), np.array([[0.1, 0.0], [0.0, 0.2]]), 1.0)
    b.update(np.array([[6.0, 6.0]]), np.array([[0.3, 0.0]]), 2.0)
    a.merge(b)
    assert a.value[0].tolist() == [0.3, 0.0] and a.value[11].tolist() == [0.0, 0.2] and a.stamp[0] == 2.0


def test_merge_removes_what_either_belief_removed():
    a, b = _search(seed=3), _search(seed=3)
    a.update(np.array([[20.0, 20.0]]), NONE, NONE, 0.0)
    b.update(np.array([[90.0, 90.0]]), NONE, NONE, 0.0)
    both = a.alive & b.alive
    a.merge(b)
    assert (a.alive == both).all() and not a.alive.all()


def test_search_switch_builds_the_search_and_off_builds_none():
    import baselines

    cfg = auv_hunt_env.make_scenario("comparison", current="uniform", current_speed=0.1)
    assert baselines.make("ipf", config=cfg).root.search is None
    pol = baselines.make("ipf_current", config=cfg)
    assert pol.root.search is not None and pol.root.params.current_search and pol.root.params.current_compensation
    with pytest.raises(ValueError, match=r"search_particles must be an integer in \[1, 1000000\]"):
        baselines.make("ipf_current", config=cfg, search_particles=0)


def test_current_field_fills_unvisited_cells_from_the_nearest_visited_one():
    m = CurrentMap(CFG)
    assert (m.field(_search().centres) == 0).all()  # nothing known yet
    m.update(np.array([[5.0, 5.0], [115.0, 115.0]]), np.array([[0.1, 0.0], [0.0, -0.1]]), 1.0)
    f = m.field(_search().centres).reshape(12, 12, 2)  # [iy, ix]
    assert f[0, 0].tolist() == [0.1, 0.0] and f[11, 11].tolist() == [0.0, -0.1]
    assert f[2, 1].tolist() == [0.1, 0.0] and f[9, 10].tolist() == [0.0, -0.1]  # nearer one corner each
