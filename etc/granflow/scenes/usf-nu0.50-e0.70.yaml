# usf-nu0.50-e0.70 - the default scene: the paper's Fig. 1 state point
# (Alam & Luding, Phys. Fluids 15(8), 2003): N = 1024 smooth inelastic disks,
# area fraction 0.50, restitution 0.70, uniform shear under Lees-Edwards
# boundaries.  Run it with `granflowd usf-nu0.50-e0.70.yaml` or as the
# service granflowd@usf-nu0.50-e0.70.  Every key has a documented default;
# override one with --set KEY=VALUE (e.g. --set run.measure=2000).
# This file resolves to the built-in default scene (granflowd --check).
name: usf-nu0.50-e0.70
particles: {count: 1024, area_fraction: 0.50, init: random}
collisions: {restitution: 0.70, tc_time: 1.0e-6}   # tc_time 0 disables the TC model
shear: {rate: 1.0}                  # 0: periodic box without shear
run:
  seed: 42
  equilibrate: 1000                 # collisions per particle, not measured
  measure: 15000                    # collisions per particle measured; 0 = until stopped
  target_error: {}                  # e.g. {N1: 0.005}: stop early once every listed
                                    # average has a trusted error this small
observables: [temperature, shear_rate, stress, collision_angles]
sampling: {series_every: 400, profile_bins: 20}
snapshots: {every_seconds: 600, keep: 3}
