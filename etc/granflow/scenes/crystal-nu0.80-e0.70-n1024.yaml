# crystal-nu0.80-e0.70-n1024 - nu = 0.80, e = 0.70, N = 1024: the paper finds
# no crystal at this dissipation (Alam & Luding, Phys. Fluids 15(8), 2003,
# section III.C, with Figs. 10-11).  Measured here: one unit of time takes
# about 280 collisions per disk (collision_frequency 550-580, both partners
# counted, over t = 0 .. 170: the dissipative fluid at nu = 0.8 is clustered
# and collides often), so 28000 + 84000 collisions per disk is t = 0 .. 100
# and 100 .. 400 measured.
name: crystal-nu0.80-e0.70-n1024
particles: {count: 1024, area_fraction: 0.80, init: random}
collisions: {restitution: 0.70, tc_time: 1.0e-6}
shear: {rate: 1.0}
run:
  seed: 42
  equilibrate: 28000                # collisions per disk, not measured (the crystal status is sampled from t = 0)
  measure: 84000                    # collisions per disk measured
observables: [temperature, shear_rate, stress, pair_distribution, collision_angles, crystal]
sampling: {series_every: 400, profile_bins: 20, gr_rmax: 5, gr_bins: 200, angle_bins: 72}
snapshots: {every_seconds: 600, keep: 3}
