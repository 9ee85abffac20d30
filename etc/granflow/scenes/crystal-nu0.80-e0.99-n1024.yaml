# crystal-nu0.80-e0.99-n1024 - nearly elastic, nu = 0.80, e = 0.99, N = 1024:
# the paper's Fig. 11 (Alam & Luding, Phys. Fluids 15(8), 2003): a somewhat
# wider crystal band than at e = 0.9, snapshot and u(y) at t = 150.
# Measured here: one unit of time takes about 250 collisions per disk
# (collision_frequency 480-520, both partners counted), so 13000 + 26000
# collisions per disk is t = 0 .. 50 and 50 .. 158 measured.
name: crystal-nu0.80-e0.99-n1024
particles: {count: 1024, area_fraction: 0.80, init: random}
collisions: {restitution: 0.99, tc_time: 1.0e-6}
shear: {rate: 1.0}
run:
  seed: 42
  equilibrate: 13000                # collisions per disk, not measured (the crystal status is sampled from t = 0)
  measure: 26000                    # collisions per disk measured
observables: [temperature, shear_rate, stress, pair_distribution, collision_angles, crystal]
sampling: {series_every: 400, profile_bins: 20, gr_rmax: 5, gr_bins: 200, angle_bins: 72}
snapshots: {every_seconds: 600, keep: 3}
