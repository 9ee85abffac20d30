# crystal-nu0.80-e0.70-n4096 - nu = 0.80, e = 0.70, N = 4096: where the paper
# finds a layered crystal that N = 1024 does not show (Alam & Luding, Phys.
# Fluids 15(8), 2003, section III.C, with Figs. 10-11).  About 280 collisions
# per disk per unit time (measured at N = 1024 and 4096), so 28000 + 84000
# collisions per disk is t = 0 .. 100 and 100 .. 400 measured (4.6 10^8
# collisions, about 40 minutes on one core).
name: crystal-nu0.80-e0.70-n4096
particles: {count: 4096, area_fraction: 0.80, init: random}
collisions: {restitution: 0.70, tc_time: 1.0e-6}
shear: {rate: 1.0}
run:
  seed: 42
  equilibrate: 28000                # collisions per disk, not measured (the crystal status is sampled from t = 0)
  measure: 84000                    # collisions per disk measured
observables: [temperature, shear_rate, stress, pair_distribution, collision_angles, crystal]
sampling: {series_every: 400, profile_bins: 20, gr_rmax: 5, gr_bins: 200, angle_bins: 72}
snapshots: {every_seconds: 600, keep: 3}
