# fig3.yaml - the paper's Fig. 3, the phase diagram: zeros of N1 and N1_c in the
# (nu, e) plane.  e from 0.3 to 0.99 (the paper's range, section II.B) times
# nu = 0.55 ... 0.80 in steps of 0.025 around the sign change (paper: nu_bar
# ~ 0.725 at e = 0.7, ~ 0.67 at e = 0.9, -> 0.62 as e -> 1).  N = 1024,
# 1000 + 15000 collisions per disk as in the paper: 99 points.
#   granflow-sweep run etc/granflow/sweeps/fig3.yaml --out sweeps/fig3
#   granflow-sweep figures sweeps/fig3
name: fig3
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99]
  particles.area_fraction: {from: 0.55, to: 0.80, step: 0.025}
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
  snapshots.every_seconds: 300
