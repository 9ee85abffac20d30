# fig2-quick.yaml - a quick Fig. 2 (minutes on 2 cores): N = 256, 500 + 5000
# collisions per disk, 9 densities at e = 0.5, 0.7, 0.9, 0.99 (36 points, ~4 s each).
#   granflow-sweep run etc/granflow/sweeps/fig2-quick.yaml --out sweeps/fig2-quick
#   granflow-sweep figures sweeps/fig2-quick
name: fig2-quick
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.5, 0.7, 0.9, 0.99]
  particles.area_fraction: [0.05, 0.15, 0.3, 0.45, 0.55, 0.65, 0.7, 0.75, 0.8]
set:
  particles.count: 256
  run.equilibrate: 500
  run.measure: 5000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
