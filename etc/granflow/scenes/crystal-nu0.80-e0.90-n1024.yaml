# crystal-nu0.80-e0.90-n1024 - crystallization at nu = 0.80, e = 0.90, N = 1024:
# the paper's Fig. 10 (Alam & Luding, Phys. Fluids 15(8), 2003): a layered
# crystal band coexisting with sheared fluid, fully formed by t = 76, snapshot
# and u(y) at t = 390, C(theta) peaks at 0, pi/3, 2 pi/3.  Measured here: one
# unit of time (strain) takes about 118 collisions per disk while the box is
# a sheared fluid and about 94 once the band has formed (the average
# collision_frequency counts both partners: 235 and 187), so 10000 + 30000
# collisions per disk is t = 0 .. about 90 (the band forms near t = 86) and
# then to about t = 400 measured.  The start is a lattice melted by 20
# elastic collisions per disk (particles.init); shear melts it within a few
# strain units.  granflowctl crystal follows the status while it runs.
name: crystal-nu0.80-e0.90-n1024
particles: {count: 1024, area_fraction: 0.80, init: random}
collisions: {restitution: 0.90, tc_time: 1.0e-6}
shear: {rate: 1.0}
run:
  seed: 42
  equilibrate: 10000                # collisions per disk, not measured (the crystal status is sampled from t = 0)
  measure: 30000                    # collisions per disk measured
observables: [temperature, shear_rate, stress, pair_distribution, collision_angles, crystal]
sampling: {series_every: 400, profile_bins: 20, gr_rmax: 5, gr_bins: 200, angle_bins: 72}
snapshots: {every_seconds: 600, keep: 3}
