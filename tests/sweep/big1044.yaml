# big1044.yaml - the >= 1000-point sweep of tests/sweep/measure-sweep.sh (not run by
# the test suite): 29 densities x 9 restitutions x 4 replicas of very short runs
# (N = 64, 50 + 200 collisions per disk, a fraction of a second each).
name: big1044
base: ../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99]
  particles.area_fraction: {from: 0.05, to: 0.75, step: 0.025}
replicas: 4
set:
  particles.count: 64
  run.equilibrate: 50
  run.measure: 200
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
