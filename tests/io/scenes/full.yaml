# Every key, none at its default.
name: "crystal-nu0.70-e0.90"
particles:
  count: 4096
  area_fraction: 0.7
  init: lattice
  temperature: 2.385
  melt: 35.5
collisions:
  restitution: 0.9
  tc_time: 0
shear:
  rate: 0.25
run:
  seed: 18446744073709551615
  equilibrate: 2500.5
  measure: 0
  target_error:
    N1: 0.005
    T: 1e-3
    theta_av: 0.25
  until_time: 1000
  stop_after_crystal: 200
observables:
  - stress
  - collision_angles
  - crystal
sampling:
  series_every: 1e6
  profile_bins: 64
  gr_rmax: 7.5
  gr_bins: 500
  angle_bins: 180
snapshots:
  every_collisions: 2.5e7
  every_seconds: 3600
  keep: 10
