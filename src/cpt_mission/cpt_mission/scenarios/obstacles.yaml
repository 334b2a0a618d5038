# Soft- and hard-obstacle variant of `paper` (issue 8; Li et al. Sec. VI field-test lesson, Li & Carter
# 2006): rocks (seen by the sonar, block the vehicle) and kelp (invisible to the sonar, slows and can
# trap the vehicle, filaments pass through) between home (80, -30) and the source (20, 0). Everything
# else is the paper scenario. Target: success >= 95 % and collisions = 0 over 1000 missions.
#
# Schema of `obstacles:` (a list; [] = none), positions in the map frame (ENU), m:
#   - kind: rock | kelp                 # required
#     center: [x, y]                    # a circle: center + radius (m; coordinates within +-1e5) ...
#     radius: r                         # (0, 1e5]
#     vertices: [[x, y], [x, y], ...]   # ... or a simple polygon, >= 3 vertices within +-1e5, either winding
#     name: text                        # optional, for plots and logs
#     # kelp only (defaults in cpt_sim.core.obstacles.Kelp):
#     speed_factor: 0.3                 # (0, 1]: ground speed inside = commanded x factor
#     trap_rate: 0.1                    # 1/s >= 0: hazard of getting entangled while moving inside
#     trap_duration: 30.0               # s >= 0: an entanglement frees itself after this long
#     release_turn: 1.5708              # rad (0, pi]: turning this far from the trapped heading frees it
#     release_grace: 10.0               # s >= 0: once free, no new entanglement for this long
# Validation: cpt_sim.core.obstacles.parse_obstacles (one-line ValueError naming obstacles[i].key).
# Home and source each keep >= 6 m of open water around them (the vehicle starts free; declaration
# near the source is not disturbed), and no rock sits on the plume's axis y ~ 0 (Maintain-Plume's
# Track-In zig-zag along the plume stays workable).

obstacles:
  - kind: rock            # chosen: on the first Find-Plume legs out of home, 14 m north-west of it
    name: home_rock
    center: [70.0, -20.0]
    radius: 4.0           # chosen: a boulder twice the vehicle's 2 m turn radius, seen at 30 m
  - kind: rock            # chosen: a ridge across the cross-flow sweep south of the plume
    name: south_ridge
    vertices: [[42.0, -32.0], [52.0, -30.0], [53.0, -26.0], [43.0, -27.0]]
  - kind: rock            # chosen: north of the plume, where the sweep turns; 15 m clear of its axis
    name: north_rock
    center: [45.0, 20.0]
    radius: 5.0           # chosen: a large rock the steering has to go around at its 2 m clearance
  - kind: kelp            # chosen: a bed beside the plume 35 m down-flow of the source, where tracing and sweeping both pass
    name: plume_kelp
    center: [55.0, -12.0]
    radius: 6.0           # chosen: 12 m across, larger than the 4 m disc Avoid-Obstacle remembers per stuck point (the bed is learnt over several)
    speed_factor: 0.3     # chosen: the vehicle still makes 0.6 m/s inside (it can back out)
    trap_rate: 0.1        # chosen: ~10 s mean before entanglement, so a crossing (12 m at 0.6 m/s) usually traps it
    trap_duration: 30.0   # chosen: an entangled vehicle waits 30 s unless it backs out (the escape manoeuvre)
  - kind: kelp            # chosen: a second bed on the sweep north of home, a polygon for the other shape type
    name: north_kelp
    vertices: [[62.0, 8.0], [72.0, 10.0], [70.0, 20.0], [60.0, 18.0]]
    speed_factor: 0.4     # chosen: thinner kelp than plume_kelp
    trap_rate: 0.05       # chosen: ~20 s mean before entanglement
