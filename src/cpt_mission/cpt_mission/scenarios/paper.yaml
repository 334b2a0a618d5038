# The `paper` scenario: Li et al., Sec. IV (Monte Carlo evaluation, Table I).
# Every key a scenario may set is here. Provenance of each value:
#   paper  = stated in Li et al.;  ref = from the cited model/implementation (Farrell 2002, pompy,
#   Li 2006, Farrell 2003/2005);  chosen = not fixed anywhere, picked by cpt for the reason given.
# Frames: map, REP-103 ENU (x east, y north), yaw rad CCW from +x; SI units throughout.

area: {x: [0.0, 100.0], y: [-50.0, 50.0]}   # paper: operation area [0,100] x [-50,50] m
source: [20.0, 0.0]     # paper: "true" source, used only for scoring and by the plume
home: [80.0, -30.0]     # paper: vehicle home = start and end of every mission
t_max: 1000.0           # paper: T_max, s; no declaration by then = "over time limit"
strategy: paper         # paper: the subsumption stack of Li et al.; peers for `cpt benchmark`: surge_cast, surge_spiral, infotaxis, particle_filter (cpt_mission/strategies.py)

flow:
  mean: [2.0, 0.0]      # paper: mean fluid velocity 2 m/s, "from left to right" (+x), m/s
  meander: large        # ref: Farrell 2002 large-meander corner noise (G=20, zeta=0.1, omega=0.2)
  K: 10.0               # ref: Farrell 2002 K_x = K_y = 10 m^2/s (paper range 1-30)
  grid_spacing: 5.0     # ref: pompy/Farrell coarse grid, 21x21 nodes over the 100 m area, m
  update_period: 0.1    # chosen: flow grid stepped every 0.1 s (filaments every 0.01 s); a test shows the flow statistics unchanged

plume:
  release_rate: 10.0    # paper: filament release rate, 1/s (Poisson)
  sigma: 0.2            # ref: pompy's centre_rel_diff_scale 2 is applied as velocity noise x dt; at the paper's dt = 0.01 s that is the SDE sigma = 2 * sqrt(0.01) = 0.2 m/sqrt(s) (as for the corner noise gain)
  r0_sq: 0.001          # ref: pompy initial filament radius^2, m^2
  gamma: 0.001          # ref: pompy growth R^2 = R0^2 + gamma t, m^2/s ("Model 2")
  q: 8.3e+8             # ref: Farrell 2002 filament content Q (molecules)
  spin_up_s: 120.0      # chosen: plume warm-up before t=0; 2.4x the 50 s the mean flow needs to cross the area, so it is full

vehicle:
  speed_mode: ground    # chosen: commanded speed over ground (the vehicle's DVL-aided speed loop); through water it would need > 2 m/s to make way up-flow
  max_speed: 4.0        # chosen: m/s; above any commanded speed, so only limits bad commands
  max_turn_rate: 1.0    # chosen: rad/s (~57 deg/s), a small AUV's yaw rate; lets counter-turns complete within lambda

sensors:
  # rate, noise_std: the simulator's sensors; rate is also the rate the nodes expect of a vehicle's
  # sensor (its default max_age). msg_type, offset, gain: how the nodes read a vehicle's sensor in
  # `cpt launch --no-sim` (docs/vehicle.md; the simulator always speaks cpt's own types).
  fluorometer:
    rate: 1.2             # chosen: 1.2 Hz, an in-situ fluorometer's ~1 Hz response (the paper notes the sample rate shapes detections); with it SIZ_T reproduces Table I (10 Hz detects nearly every filament: error ~1 m, T_D ~55 s)
    noise_std: 0.0        # chosen: noise-free like the paper's binary detector
    msg_type: cpt_interfaces/Concentration  # chosen: cpt's own message (the simulator's); a vehicle may give std_msgs/Float32 etc.
    offset: 0.0           # chosen: concentration = gain * (raw - offset); 0 = the reading is already in the threshold's unit (e.g. set the dark reading here)
    gain: 1.0             # chosen: 1 = no scaling (raw units per threshold unit, e.g. ppb per volt)
  current:
    rate: 10.0            # chosen: the control rate, every tick sees a fresh sample
    noise_std: 0.1        # paper: additive white Gaussian noise on the measured flow; std chosen 0.1 m/s (5 % of the mean)
    msg_type: geometry_msgs/TwistStamped  # chosen: the water velocity in map as a twist (the simulator's)
  nav:
    rate: 10.0            # chosen: the control rate
    noise_std: 0.0        # chosen: ideal navigation (the paper assumes known positions)
    msg_type: nav_msgs/Odometry  # chosen: REP-105 odometry map -> base_link (the simulator's)
  max_age:                # s a node's latest sample may be old before its tick is stale (free-running: a vehicle, --realtime)
    odom: null            # chosen: null = 2.5 periods of sensors.nav.rate + 0.5 s latency allowance (10 Hz: 0.75 s)
    current: null         # chosen: null = 2.5 periods of sensors.current.rate + 0.5 s (a 1 Hz meter 0.3 s late: 3.0 s, never stale)
    fluorometer: null     # chosen: null = 2.5 periods of sensors.fluorometer.rate + 0.5 s (1.2 Hz: 2.58 s)
  sonar: {angle_min: -1.5708, angle_max: 1.5708, angle_increment: 0.05236, range_min: 0.5, range_max: 30.0}  # chosen: forward-looking +-90 deg in 3 deg beams out to 30 m (hard obstacles only)

behaviors:                # angles in rad (REP-103), speeds m/s over ground, times s
  threshold: 1.0          # chosen: binary detector, concentration > threshold (Sec. III-A); 1.0 is far below a filament's core (~1e9) so the plume's extent barely depends on it
  lambda_s: 2.0           # chosen: lambda, Track-Out time before contact counts as lost and an LCDP is made; middle of the 1-3 s paper-family range
  find_plume:
    speed: 2.5            # chosen: searching is area-limited, faster than tracing, below the 4 m/s limit
    sweep_angle: 0.2618   # chosen: 15 deg tilt of each cross-flow leg towards the progression direction: ~4 legs sweep the area
    margin: 6.0           # chosen: legs reverse 6 m inside the area edge (two turn radii plus a tick), so the vehicle stays inside
    flow_tau: 2.0         # chosen: low-pass of the measured flow, ~6x noise reduction, lag << the ~31 s meander period
  maintain_plume:
    beta: 0.7854          # chosen: beta = 45 deg Track-In offset from up-flow, the wide end of the 20-45 deg paper-family range: at a 1.2 Hz fluorometer it re-crosses the plume often enough
    beta_out: 0.7854      # chosen: 45 deg Track-Out offset after the counter-turn, a steeper cut back across the plume
    counter_turn_delay: 0.3  # chosen: 3 ticks without detection before counter-turning, so gaps between filaments are not exits
    speed: 2.0            # chosen: tracing speed, REMUS-class, equal to the mean flow
    flow_tau: 2.0         # chosen: as find_plume
  reacquire_plume:
    leaf_radius: 5.0      # chosen: cloverleaf petal radius; 10 m reach covers the plume's lateral meander over one petal
    leaf_angles: [1.0472, -1.0472, 3.1416]  # chosen: petal axes +60, -60, 180 deg from up-flow (first petal away from the searched side)
    n_segments: 8         # chosen: waypoints per petal (45 deg of arc)
    accept_radius: 1.0    # chosen: waypoint reached within 1 m (0.5 s at 2 m/s)
    max_duration: 60.0    # chosen: casting bounded to 60 s (~100 m of cloverleaf path plus turns), then Find-Plume
    speed: 2.0            # chosen: as tracing
    flow_tau: 2.0         # chosen: as find_plume
  plume_map:              # Construct-Plume-Map (Farrell, Pang & Li 2003 HMM); off in the paper's evaluation
    enabled: false        # paper: "the current test runs ... evaluate Find-Plume", so a failed Reacquire reverts to Find-Plume
    cell: 2.5             # chosen: 40 x 40 cells over the area, cost per tick in cpt bench (plume_map_tick_us)
    spread: 1.0           # chosen: odor spread (diffusion) of the transitions, m^2/s
    p_detect: 0.1         # chosen: P(detection | odor in the vehicle's cell) per 0.1 s tick: intermittent plume
    p_false: 0.002        # chosen: P(detection | no odor): a rare false alarm
    window: 60.0          # chosen: s of detection history the source-likelihood (backward) pass uses
    evidence_weight: 0.1  # chosen: tempering of the per-tick evidence (ticks are correlated)
    evidence_period: 1.0  # chosen: s of misses in one cell scored at once (0.1 x 10 Hz = one observation per second); 0 = every tick, exact
    max_duration: 90.0    # chosen: s the vehicle heads for the most likely source before Find-Plume resumes
    min_probability: 0.05 # chosen: the most likely region must hold this much probability to be used
    goal_radius: 5.0      # chosen: m, the region counts as reached within 5 m
    speed: 2.0            # chosen: as tracing
  avoid_obstacle:         # Avoid-Obstacle (Li & Carter 2006); active only when the scenario has obstacles
    safety_distance: 8.0  # chosen: m, a sonar return on the wanted path (its turn, then 8 m straight = 4 s at 2 m/s) takes over
    release_distance: 12.0  # chosen: m, the wanted path must be free this far (after its turn) to hand back: hysteresis over 8 m
    clearance: 2.0        # chosen: m every predicted path point keeps from every return; 3 deg beams are 1.6 m apart at 30 m, so no path slips between two into a rock
    heading_step: 0.0873  # chosen: 5 deg between candidate headings (72 candidates)
    path_step: 1.0        # chosen: m between predicted path samples; between two the path is still >= 1.94 m from a return
    min_speed: 1.0        # chosen: m/s when no heading is free at the wanted speed: a 1 m turn radius
    side_penalty: 0.5236  # chosen: 30 deg extra cost for passing a rock on the other side than on the last tick (no dithering)
    contact_memory: 120.0 # chosen: s sonar returns are remembered; rocks do not move, and it covers circling one behind the +-90 deg sonar
    contact_cell: 0.5     # chosen: m, one remembered return per cell, well under the clearance (a 5 m rock is ~60 cells)
    max_contacts: 3000    # chosen: cells at most (oldest dropped), far above the scenario's rocks
    speed: null           # chosen: null = the lower layers' speed while steering around
    stuck_window: 4.0     # chosen: s over which progress over ground is judged (8 m at 2 m/s averages turns out)
    progress_ratio: 0.5   # chosen: stuck if less than half the expected progress was made (kelp leaves 30 %)...
    min_expected_speed: 0.5  # chosen: ...while at least 0.5 m/s of progress was commanded (drift from the measured current accounted for)
    held_ratio: 0.15      # chosen: held (entangled) if under 15 % of the expected motion in the last second (kelp drag leaves 30 %)
    escape_duration: 12.0 # chosen: s, longest escape manoeuvre (back out the way it came in)
    escape_speed: 2.0     # chosen: m/s during the escape
    escape_margin: 2.0    # chosen: m of own track behind the last point of normal progress (the kelp edge) the escape heads for
    escape_turn: 2.618    # chosen: 150 deg turn-back first: reverses course and frees an entangled vehicle (kelp releases at a 90 deg turn)
    soft_radius: 4.0      # chosen: m, a stuck point becomes a virtual obstacle (disc) this big: the part of the bed it met, not the water around
    soft_offset: 2.0      # chosen: m the disc centre lies ahead of the stuck point (the detector fires ~2 m inside a bed; the bed is ahead)
    soft_memory: 300.0    # chosen: s a disc is kept; a guess from one stuck point must not wall off water the plume leads into for the whole mission
    max_soft: 16          # chosen: discs kept at most (oldest dropped)
    track_memory: 60.0    # chosen: s of own track kept to find the way back out
  surge_cast:             # peer: surge up-flow, GSL's three casts across the flow when lost (Kennedy & Marsh 1974; MAPIRlab GasSourceLocalization surge_cast); LCDPs -> Declare-Source
    surge_speed: 2.0      # chosen: as tracing (maintain_plume.speed)
    search_speed: 2.0     # chosen: as the cloverleaf (reacquire_plume.speed)
    max_duration: 60.0    # chosen: the cast is abandoned after 60 s, as the cloverleaf
    flow_tau: 2.0         # chosen: as find_plume
    accept_radius: 1.0    # chosen: m, a leg ends 1 m short of its waypoint's line (as the cloverleaf's 1 m waypoint radius)
    cast_step: 4.0        # tuned on seeds 7 (results/tune_surge_cast.json): m, GSL's step (first cast s across, then 2s back twice), the better of 2 and 4 m (48 vs 39 of 62; GSL sets its step per environment)
    explore_step: 1.0     # chosen: m, GSL's exploration draws random goals within +-0.5 m of the robot; scaled as the step (GSL 1 m -> 2 m)
    explore_speed: 0.5    # chosen: m/s, GSL's robot walks its 0.5 m goals with 2 s stops (~0.2 m/s); at 0.5 m/s the vehicle turns within 0.5 m and walks the goals
    explore_duration: 0.0 # tuned on seeds 7 (results/tune_surge_cast.json): s of GSL's random-walk exploration after the casts (GSL: forever), then Find-Plume: none beats 120 s (48 vs 27 of 62): the plume lost up-flow of the source does not come back there
    seed: 0               # chosen: the exploration's own generator seed, the same in runner and node
    declare:              # surge-cast's own declaration rule (its LCDPs -> Declare-Source); any declare.* given by a file or --set replaces it
      method: siz_t       # tuned on seeds 7 (results/tune_surge_cast.json): SIZ_T beats refined on its few LCDPs (48 vs 22 of 62)
      eps_t: 8.0          # tuned on seeds 7 (results/tune_surge_cast.json): m, best of 6-12 m (the paper's 6 m / 6 LCDPs: 1 of 62; 7 of 62 spurious at 8 m / 3)
      n_dec: 3            # tuned on seeds 7 (results/tune_surge_cast.json): the cast's LCDPs near the source are few: three within 8 m
  surge_spiral:           # peer: surge up-flow, GSL's square spiral when lost (Hayes, Martinoli & Goodman 2002 spiral-surge; GSL surge_spiral); LCDPs -> Declare-Source
    surge_speed: 2.0      # chosen: as tracing
    search_speed: 2.0     # chosen: as the cloverleaf
    max_duration: 180.0   # chosen: s, only a spiral held up (an obstacle) is cut short: GSL's spiral has no time limit, cpt's ends at spiral_max_radius (a 24 m one takes ~90 s)
    flow_tau: 2.0         # chosen: as find_plume
    accept_radius: 1.0    # chosen: m, as surge_cast
    spiral_step: 4.0      # chosen: m, GSL's initSpiralStep (the first leg): the turn diameter at 2 m/s, the shortest leg the vehicle flies as a leg
    spiral_gap: 4.0       # chosen: m, GSL's spiralStep_increment (turns this far apart): twice the plume's width near the source
    spiral_max_radius: 24.0  # tuned on seeds 7 (results/tune_surge_spiral.json): m, the spiral ends within 24 m of the loss point (GSL's is unbounded): better than 12 m (124 vs 104 of 125 with refined)
    explore_step: 1.0     # chosen: m, as surge_cast (unused while explore_duration is 0)
    explore_speed: 0.5    # chosen: m/s, as surge_cast
    explore_duration: 0.0 # chosen: no exploration after the spiral: GSL's spiral is unbounded and explores only when obstacles block it, so cpt hands back to Find-Plume
    seed: 0               # chosen: as surge_cast
    declare:              # surge-spiral's own declaration rule; any declare.* given by a file or --set replaces it
      method: refined     # tuned on seeds 7 (results/tune_surge_spiral.json): refined declares 124 of 125, 1 spurious (SIZ_T at 10 m / 6: 122, 3 spurious; the paper's 6 m / 6: 3)
      eps_t: 6.0          # tuned on seeds 7 (results/tune_surge_spiral.json): m, refined's zone (refined_eps null = eps_t), as refined was tuned
      n_dec: 6            # tuned on seeds 7 (results/tune_surge_spiral.json): unused by refined (its window is refined_n_dec)
  infotaxis:              # peer: Vergassola, Villermaux & Shraiman 2007 (Nature 445), as OTTO implements it; declares itself, then goes home
    cell: 2.5             # chosen: m, posterior grid 40 x 40 (the plume map's); the model convolves the cell's own spread in
    step: 2.0             # ref: one move to a neighbouring point per observation (Vergassola), 2 m = one 1.2 Hz sample at 2 m/s
    moves: 8              # chosen: headings of the candidate moves, the axes and diagonals (OTTO's grid: the 4 axes; a vehicle can take any heading); no "stay" (neither reference has it)
    margin: 2.0           # chosen: m, candidates this close to the area's edge are not taken
    find_probability: 0.0 # tuned on seeds 7 (results/tune_infotaxis.json): a vehicle does not see the source it passes over; ruling its cells out (OTTO's 1) erases the source's own (1: <= 48 %, 0: 100 % success)
    speed: 2.0            # chosen: as tracing
    flow_tau: 30.0        # chosen: s, the model's mean flow: low-pass over about one large-meander period (~31 s)
    declare_std: 3.0      # tuned on seeds 7 (results/tune_infotaxis.json): m, declare when the posterior's spread sqrt(sum P |r - mean|^2) is at most 3 m (GrGSL's rule): 50 / 50, error 1.25 m, T_D 162 s (2 m: 50 / 50, 198 s)
    declare_samples: 5    # chosen: ...for 5 samples in a row (~4 s), so one burst of hits does not declare
    model: calibrated     # chosen: the simulator's measured hit map (scripts/peer_encounter_fit.py); vergassola = the parametric encounter rate
    hit_along: &hit_along [0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 75.0]  # chosen: m down-flow of the source, the calibrated profiles' knots (dense where the ribbon narrows)
    hit_peak: &hit_peak [0.7793, 0.6899, 0.5214, 0.4372, 0.3802, 0.3145, 0.2603, 0.229, 0.2082, 0.1804, 0.1626, 0.1429, 0.1321, 0.1193, 0.1142]  # calibrated on seeds 7 (scripts/peer_encounter_fit.py: 20 missions' plumes x 600 samples): P(hit) on the axis at each knot
    hit_width: &hit_width [0.1607, 0.3298, 0.5207, 0.7073, 0.9101, 1.3539, 2.1629, 2.9738, 3.7749, 5.4143, 7.1394, 10.2241, 12.9082, 18.064, 21.4003]  # calibrated on seeds 7 (the same fit): m, cross-flow std of P(hit) at each knot
    hit_upflow: 0.071     # calibrated on seeds 7 (the same fit): m, the edge up-flow of the source (the filament plume has no odor there)
    source_spread: 0.0    # chosen: m, a hypothesis is a point (the grid adds its cell's spread)
    rate: 0.561           # ref+fit: Vergassola's R (1/s) for model=vergassola, maximum-likelihood fit to the same hit map with a = 1 m (scripts/peer_encounter_fit.py)
    diffusivity: 3.627    # ref+fit: Vergassola's D (m^2/s), same fit
    lifetime: 1.0e+6      # ref+fit: Vergassola's tau (s); the fit runs to infinity (the area bounds the plume)
    searcher_size: 1.0    # chosen: Vergassola's searcher size a (m); the fit cannot tell 0.1 from 1 m
    p_false: 0.001        # chosen: false-alarm floor per sample: one unexplained hit must not zero the posterior
    evidence_weight: 0.6  # tuned on seeds 7 (results/tune_infotaxis.json): each sample's likelihood to the power 0.6, as consecutive 1.2 Hz samples are correlated (0.15: <= 50 %, 0.3: 98 %, 0.6: 100 %)
  particle_filter:        # peer: Li, Meng, Wang & Zeng 2011 (Auton. Robots 30) as MAPIRlab GSL's particle_filter; declares itself, then goes home
    n_particles: 2000     # chosen: source hypotheses, ~1 per m^2 once the cloud is 40 x 40 m (GSL's 500 are for rooms)
    seed: 0               # chosen: the filter's own generator seed (generation, resampling), the same in runner and node
    resample_ess: 0.25    # ref: GSL resamples when the effective sample size falls below N/4
    resampling: regenerate  # ref: GSL's: heavy particles spawn, light ones survive at 1/3, the wind history refills; jitter = systematic resampling + jitter
    spawn_std: 1.0        # ref: GSL, m, std of a heavy particle's children
    max_spawn: 5          # ref: GSL, children of one particle at most
    keep_light: 0.3333333333333333  # ref: GSL, a particle lighter than 1/N survives with probability 1/3
    jitter: 0.5           # chosen: m, the noise after systematic resampling (resampling=jitter), a fifth of the plume's width 10 m down-flow
    wind_dt: 1.0          # ref: GSL deltaT, s, the wind history's averaging period
    wind_history: 30      # ref: GSL numberOfWindObs, averages kept (30 s, 60 m up-flow at 2 m/s)
    flow_tau: 30.0        # chosen: as infotaxis
    speed: 2.0            # chosen: as tracing
    lost_s: 60.0          # chosen: s without a detection before Find-Plume sweeps again (as the cloverleaf's 60 s)
    convergence: largest_axis  # tuned on seeds 7 (results/tune_particle_filter.json): the std along the cloud's longest axis (48 / 50; GSL's rms distance from the mean, 46 / 50)
    declare_spread: 2.5   # tuned on seeds 7 (results/tune_particle_filter.json): m, declare at a convergence measure of 2.5 m (1.5 m: <= 76 %, most misses over time)
    min_detections: 20    # tuned on seeds 7 (results/tune_particle_filter.json): 20 detections first (5: 10 of 50 spurious, a burst far down-flow collapses the cloud at the vehicle)
    declare_samples: 1    # tuned on seeds 7 (results/tune_particle_filter.json): the first converged sample declares (10 in a row: 40 / 50, more over time)
    model: calibrated     # chosen: as infotaxis
    hit_along: *hit_along  # chosen: as infotaxis
    hit_peak: *hit_peak   # calibrated on seeds 7: as infotaxis
    hit_width: *hit_width  # calibrated on seeds 7: as infotaxis
    hit_upflow: 0.071     # calibrated on seeds 7: as infotaxis
    source_spread: 0.0    # chosen: m, a particle is a point
    rate: 0.561           # ref+fit: as infotaxis
    diffusivity: 3.627    # ref+fit: as infotaxis
    lifetime: 1.0e+6      # ref+fit: as infotaxis
    searcher_size: 1.0    # chosen: as infotaxis
    p_false: 0.001        # chosen: as infotaxis
    evidence_weight: 1.0  # tuned on seeds 7 (results/tune_particle_filter.json): untempered (0.5: <= 66 %, the cloud converges too late)
  declare_source:
    declared_radius: 1.0  # chosen: the declared point counts as visited within 1 m (mission.visit_declared), inside the camera's ~2 m footprint
    speed: 3.0            # chosen: transit home without sensing needs, faster than tracing
    dwell_s: 3.0          # chosen: hold 3 s over the declared point when visiting it (the camera fires after 1 s)
  geofence:               # the operating area (area.x, area.y) as the top layer: turn back outside it, abort when carried out
    enabled: null         # chosen: null = on for a vehicle (cpt launch --no-sim), off in simulation: the paper's evaluation has none, and 6 of 300 paper missions trace the plume past the area's edge (up to 22 m), so on it would move Table I
    margin: 10.0          # chosen: m, the fence lies 10 m outside the area: the lower layers' edge turns (Find-Plume reverses 6 m inside) never reach it; back inside the area it hands back
    speed: 2.0            # chosen: m/s over ground back towards the area, as tracing
    abort_after: 60.0     # chosen: s beyond the fence in one stretch, then abort (a vehicle that can make way is back within ~5 s)

obstacles: []           # paper: open water; see the `obstacles` scenario for the schema (rocks, kelp)

declare:
  method: siz_t         # paper: SIZ_T (Eqs. 1-3); joe2005 = Farrell 2005 rule; refined = cpt's improvement
  eps_t: 6.0            # paper: epsilon_T, m
  n_dec: 6              # paper: N_dec
  flow_heading: null    # chosen: direction the flow goes to (rad), only if no LCDP carries a measured flow; null = mean of the LCDPs' flows
  joe_count: 3          # ref: Farrell, Pang, Li 2005 - the three most up-flow last detection points
  joe_spread: 4.0       # ref: ... must differ along the flow by less than 4 m
  refined_eps: null     # chosen: refined zone diagonal in the flow frame; null = eps_t (the paper's zone size)
  refined_n_dec: 7            # chosen (Monte Carlo): the refined window holds 7 LCDPs, one more than N_dec, since up to 2 may be strays
  refined_inlier_radius: 5.0  # chosen (MC): LCDPs farther than 5 m from the window median are strays
  refined_max_outliers: 2     # chosen (MC): two strays tolerated per window (meander-displaced hits)
  refined_long_contact_s: 1.0 # chosen: a contact longer than 1 s spans more than one 1.2 Hz fluorometer sample (the plume is wider than one crossing)...
  refined_max_long_contacts: 1 # chosen (MC): ...and at most one such contact in the window (near the source the plume is narrow)
  refined_max_span_s: 120.0   # chosen (MC): the window's LCDPs within 120 s (near the source the plume is re-found within a petal; 2-3x the median there)
  refined_n_stall: 3          # chosen: the newest 3 LCDPs must have stopped moving up-flow...
  refined_progress_tol: 3.0   # chosen (MC): ...by more than 3 m (near the source the vehicle still creeps up-flow by ~0.5 m per LCDP)
  refined_history_s: 120.0    # chosen: no LCDP of the last 120 s may lie...
  refined_upflow_margin: 5.0  # chosen: ...more than 5 m up-flow of the zone...
  refined_cross_band: 10.0    # chosen: ...within a 10 m cross-flow band (about a plume width near the source)
  refined_along_quantile: 0.9 # chosen: estimate at the 0.9 quantile of the LCDPs' up-flow coordinate...
  refined_along_offset: 1.0   # chosen: ...plus 1 m up-flow (LCDPs are last detections, down-flow of the source)
  refined_fallback_after_s: 600.0 # chosen (MC): after 600 s of LCDPs without a declaration, declare the most up-flow dense LCDP spot...
  refined_fallback_min_lcdps: 5   # chosen (MC): ...one with >= 5 LCDPs...
  refined_fallback_radius: 2.0    # chosen (MC): ...within 2 m (repeated losses at one place = the plume's up-flow end)
  refined_flow_window: 0      # chosen: mean flow over all LCDPs (0 = all) for the flow frame

mission:
  control_period: 0.1   # chosen: behaviors and arbiter run at 10 Hz, the sensor rate
  success_radius: 10.0  # paper: success = declared within 10 m of the true source; also the T_D start radius
  arrival_radius: 2.0   # chosen: the references' rule (GSL distance_found, OTTO's source cell): the vehicle came within 2 m of the source by T_max (t_arrive_s), about the camera's footprint
  home_radius: 2.0      # chosen: mission complete within 2 m of home, m
  command_timeout: 0.5  # chosen: s of ROS time a layer's command counts at the arbiter (5 control periods; 1 m at 2 m/s); a vehicle simulator's clock at R x real time multiplies the nodes' scheduling jitter by R: raise it with R
  visit_declared: false # paper: the vehicle returns home directly after declaring; true: visit the declared point and verify it with the camera (Sec. V)

camera:                 # Source-Verification camera (used when mission.visit_declared is true)
  trigger_radius: 1.5   # chosen: one picture within 1.5 m of the declared point (the visit holds within 1 m)
  settle_s: 1.0         # chosen: not before 1 s after the declaration, so runner and graph fire at the same tick
  turbidity: 0.2        # chosen: moderately clear coastal water (0 clear, 1 murky)
