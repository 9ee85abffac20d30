# fig6-quick.yaml - a quick Fig. 6 (about a minute on 2 cores): e = 0.7,
# nu = 0.1 ... 0.8, N = 256, 500 + 5000 collisions per disk (8 points).
#   granflow-sweep run etc/granflow/sweeps/fig6-quick.yaml --out sweeps/fig6-quick
#   granflow-sweep figures sweeps/fig6-quick
name: fig6-quick
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.7]
  particles.area_fraction: {from: 0.1, to: 0.8, step: 0.1}
set:
  particles.count: 256
  run.equilibrate: 500
  run.measure: 5000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
