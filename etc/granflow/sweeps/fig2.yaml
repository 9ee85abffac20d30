# fig2.yaml - the paper's Fig. 2 (Alam & Luding 2003): N1, N1_k and N1_c against
# the area fraction from the dilute to the dense limit, at e = 0.5, 0.7, 0.9, 0.99,
# with the dense region (the sign change, inset of Fig. 2a; Fig. 4 densities
# 0.6, 0.7, 0.725, 0.75) refined.  Paper's run: N = 1024, 1000 collisions per
# disk to reach the steady state, then 15000 measured (section III.A).
# 76 points of ~16e6 collisions each (about 1 min per point per core).
#   granflow-sweep run etc/granflow/sweeps/fig2.yaml --out sweeps/fig2
#   granflow-sweep figures sweeps/fig2
name: fig2
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.5, 0.7, 0.9, 0.99]
  particles.area_fraction:
    - {from: 0.05, to: 0.65, step: 0.05}
    - 0.7
    - 0.725
    - 0.75
    - 0.775
    - 0.8
    - 0.85
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
  snapshots.every_seconds: 300
