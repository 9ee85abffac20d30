# fig3-quick.yaml - a quick phase diagram (minutes on 2 cores): N = 256,
# 500 + 5000 collisions per disk, e = 0.3 ... 0.99 times nu = 0.55 ... 0.80
# in steps of 0.05 (36 points, ~4 s each).
#   granflow-sweep run etc/granflow/sweeps/fig3-quick.yaml --out sweeps/fig3-quick
#   granflow-sweep figures sweeps/fig3-quick
name: fig3-quick
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3, 0.5, 0.7, 0.8, 0.9, 0.99]
  particles.area_fraction: {from: 0.55, to: 0.80, step: 0.05}
set:
  particles.count: 256
  run.equilibrate: 500
  run.measure: 5000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
