# tiny.yaml - the 4-point sweep of tests/sweep/test-local.sh (seconds on 2 cores)
name: tiny
base: ../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes:
  particles.area_fraction: [0.6, 0.8]
  collisions.restitution: [0.7, 0.9]
set:
  particles.count: 256
  run.equilibrate: 200
  run.measure: 6000                 # long enough for trusted errors (docs/errors.md)
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
