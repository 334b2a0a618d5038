# The `paper` scenario: Li et al., Sec. IV (Monte Carlo evaluation, Table I).
# Every key a scenario may set is here. Provenance of each value:
#   paper  = stated in Li et al.;  ref = from the cited model/implementation (Farrell 2002, pompy,
#   Li 2006, Farrell 2003/2005);  chosen = not fixed anywhere, picked by cpt for the reason given.
# Frames: map, REP-103 ENU (x east, y north), yaw rad CCW from +x; SI units throughout.

area: {x: [0.0, 100.0], y: [-50.0, 50.0]}   # paper: operation area [0,100] x [-50,50] m
source: [20.0, 0.0]     # paper: "true" source, used only for scoring and by the plume
home: [80.0, -30.0]     # paper: vehicle home = start and end of every mission
t_max: 1000.0           # paper: T_max, s; no declaration by then = "over time limit"

flow:
  mean: [2.0, 0.0]      # paper: mean fluid velocity 2 m/s, "from left to right" (+x), m/s
  meander: large        # ref: Farrell 2002 large-meander corner noise (G=20, zeta=0.1, omega=0.2)
  K: 10.0               # ref: Farrell 2002 K_x = K_y = 10 m^2/s (paper range 1-30)
  grid_spacing: 5.0     # ref: pompy/Farrell coarse grid, 21x21 nodes over the 100 m area, m
  update_period: 0.1    # chosen: flow grid stepped every 0.1 s (filaments every 0.01 s); a test shows the flow statistics unchanged

plume:
  release_rate: 10.0    # paper: filament release rate, 1/s (Poisson)
  sigma: 2.0            # ref: pompy centre-line relative dispersion, m/sqrt(s), scaled with sqrt(dt)
  r0_sq: 0.001          # ref: pompy initial filament radius^2, m^2
  gamma: 0.001          # ref: pompy growth R^2 = R0^2 + gamma t, m^2/s ("Model 2")
  q: 8.3e8              # ref: Farrell 2002 filament content Q (molecules)
  spin_up_s: 120.0      # chosen: plume warm-up before t=0; 2.4x the 50 s the mean flow needs to cross the area, so it is full

vehicle:
  speed_mode: ground    # chosen: commanded speed over ground (the vehicle's DVL-aided speed loop); through water it would need > 2 m/s to make way up-flow
  max_speed: 4.0        # chosen: m/s; above any commanded speed, so only limits bad commands
  max_turn_rate: 1.0    # chosen: rad/s (~57 deg/s), a small AUV's yaw rate; lets counter-turns complete within lambda

sensors:
  fluorometer: {rate: 10.0, noise_std: 0.0}  # chosen: 10 Hz = control rate; noise-free (the paper's binary detector has no noise model)
  current: {rate: 10.0, noise_std: 0.1}      # paper: additive white Gaussian noise on the measured flow; std chosen 0.1 m/s (5 % of the mean)
  nav: {rate: 10.0, noise_std: 0.0}          # chosen: ideal navigation (the paper assumes known positions)

declare:
  method: siz_t         # paper: SIZ_T (Eqs. 1-3); joe2005 = Farrell 2005 rule; refined = cpt's improvement
  eps_t: 6.0            # paper: epsilon_T, m
  n_dec: 6              # paper: N_dec

mission:
  control_period: 0.1   # chosen: behaviors and arbiter run at 10 Hz, the sensor rate
  success_radius: 10.0  # paper: success = declared within 10 m of the true source; also the T_D start radius
  home_radius: 2.0      # chosen: mission complete within 2 m of home, m
  visit_declared: false # paper: the vehicle returns home directly after declaring
