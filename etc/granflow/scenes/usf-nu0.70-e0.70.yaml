# usf-nu0.70-e0.70 - the paper's dense sheared fluid at nu = 0.70, e = 0.70
# (Alam & Luding, Phys. Fluids 15(8), 2003): Fig. 4(b) snapshot, Fig. 5(b)
# g(r), Fig. 8(b) polar C(theta); nu = 0.725 is where N1 changes sign
# (theta_av near -45 degrees, Fig. 9).  N = 1024, 1000 collisions per disk to
# equilibrate and 15000 measured, as in the paper (section II.B).  Above
# nu = 0.45 the start is a lattice melted by 20 elastic collisions per disk
# (particles.init, README "Scene keys").  Pictures: scripts/granflow-plot
# gr|ctheta|profiles|crystal STATE_DIR/results.h5, disks SNAPSHOT.h5.
name: usf-nu0.70-e0.70
particles: {count: 1024, area_fraction: 0.70, init: random}
collisions: {restitution: 0.70, tc_time: 1.0e-6}
shear: {rate: 1.0}
run:
  seed: 42
  equilibrate: 1000                 # collisions per disk, not measured
  measure: 15000                    # collisions per disk measured
observables: [temperature, shear_rate, stress, pair_distribution, collision_angles, crystal]
sampling: {series_every: 400, profile_bins: 20, gr_rmax: 5, gr_bins: 200, angle_bins: 72}
snapshots: {every_seconds: 600, keep: 3}
