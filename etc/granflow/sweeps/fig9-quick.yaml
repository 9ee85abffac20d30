# fig9-quick.yaml - a quick Fig. 9 (about a minute on 2 cores): e = 0.7, 0.9,
# nu = 0.55 ... 0.80 in steps of 0.05, N = 256, 500 + 5000 collisions per disk
# (12 points).
#   granflow-sweep run etc/granflow/sweeps/fig9-quick.yaml --out sweeps/fig9-quick
#   granflow-sweep figures sweeps/fig9-quick
name: fig9-quick
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.7, 0.9]
  particles.area_fraction: {from: 0.55, to: 0.80, step: 0.05}
set:
  particles.count: 256
  run.equilibrate: 500
  run.measure: 5000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
