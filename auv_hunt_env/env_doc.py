"""`AUVHuntEnv`'s documentation (its docstring): agents, spaces, rewards, starting state, episode end, arguments."""

ENV_DOC = """Multi-AUV cooperative target hunting in a 2-D surface-water area (pymunk).

    A team of AUVs searches a walled square area with obstacles for evading
    targets and must surround each one with at least `capture_count` working
    AUVs within `capture_radius` (`capture_rule="surround"`, the default: the
    walls, obstacles and broken AUVs within `capture_wall_radius` of the target
    close the surround too; `"hull"`: the AUVs alone). Reproduces the setting
    of "Multi-AUV Cooperative Target Hunting Based on Improved Potential Field
    in a Surface-Water Environment", Applied Sciences 8(6) 973 (2018); see docs/spec.md for the precise reading.

    ## Agents
    `learners="pursuers"` (default): agents `auv_0..auv_{n-1}`, targets run the
    built-in behaviour (random walk, flee once an AUV is sensed).
    `learners="targets"`: agents `target_0..`, the pursuers are driven by
    `pursuer_policy` (an object with `reset(seed)` and `act(observations) ->
    actions`, fed the pursuers' observations). `learners="all"`: both teams.

    ## Action Space
    `action_type="continuous"`: `Box(-1, 1, (2,), float32)`, the desired
    velocity as a fraction of the team's max speed. Each component is clipped to
    [-1, 1] (infinities included) and a vector longer than 1 is scaled to unit
    length. NaN, a wrong shape, a missing active agent or a name that is not
    an agent raise `ValueError`; actions for agents already done (broken AUVs,
    caught targets) are ignored, so `env.step(policy.act(observations))` works.
    `action_type="discrete"`: `Discrete(9)`, headings 0, 45, ..., 315 degrees
    counter-clockwise from +x at full speed, and 8 = stop.
    The body reaches the demanded velocity within `accel_time` (default one
    control step); the ocean current is added on top.

    ## Observation Space
    One flat float32 `Box`, identical in layout for every agent of a team;
    `env.unwrapped.observation_layout(team)` names its parts (`decode`,
    `physical`). Pursuers: own position and velocity, `n_rays` sonar distances,
    per target (found, caught, relative position, velocity, age of the
    information; zeros until found), per teammate (working, relative position,
    velocity), the coarse explored map (fraction explored per cell), time.
    Targets: own position and velocity, sonar, per AUV (sensed, relative
    position, velocity; zeros unless within `target_sensing_range`), time.
    With a finite `comm_range`, each AUV's targets and explored map are what its
    communication group knows, and teammates outside the group read as zeros.

    ## Rewards
    Pursuers (each agent): team terms `capture` (`reward_capture` per target
    caught), `detection` (per target first found), `explore` (times the newly
    explored fraction of the area), `time` (every step); own terms `collision`
    (per obstacle or wall contact) and `approach` (per metre closer to the
    nearest known free target, default weight 0). Targets: `survival` per step
    free, `caught` once. `infos[agent]["reward_terms"]` names every term.

    ## Starting State
    Obstacles (fixed by the scenario or drawn per seed: circles and convex
    polygons, `obstacle_gap` apart), then AUVs and targets uniformly in free
    space (or at the scenario's positions), every target at least
    `sensing_range + start_clearance` from every AUV. All bodies at rest.

    ## Episode End
    Terminated for all: every target caught (success); an AUV touched an
    obstacle, broken AUV or wall with `collision="fail"`; no working AUV left.
    A broken AUV is terminated alone (PettingZoo agent death) and stays as an
    obstacle; so is a caught target when targets are agents. Truncated for all
    after `max_cycles` steps. At the end every agent's `infos` holds
    `episode`: success, hunting_time_s, steps, total_path_length_m,
    collisions, captures, breakdowns, coverage, pinned_fraction (the mean
    over targets of the fraction of their free steps spent within
    `capture_wall_radius` of a surface), and the agent's return `r`
    and length `l` as Stable-Baselines3's Monitor reports them.

    ## Arguments
    `scenario`: a name of `auv_hunt_env.SCENARIOS` or a `HuntConfig`;
    `render_mode`: None, "rgb_array" or "human"; `pursuer_policy`: team policy
    for the pursuers when they are not learners; `**overrides`: any
    `HuntConfig` field (validated, `ValueError` naming the field).
    """
