# crystal-map-claim-nu080-tc6.yaml - crystal-map-claim-nu080.yaml at t_c = 1e-6
# (the paper does not give its t_c).
#   nice -n 15 granflow-sweep run etc/granflow/sweeps/crystal-map-claim-nu080-tc6.yaml --out /work/crystal-runs/claim-nu080-tc6 --jobs 1
name: crystal-map-claim-nu080-tc6
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [4096]
  collisions.tc_time: [1.0e-6]
  particles.area_fraction: [0.8]
  collisions.restitution: [0.7]
replicas: 3
snapshots_after_done: last
set:
  particles.init: random
  run.equilibrate: 1000
  run.measure: 0
  run.until_time: 400
  run.stop_after_crystal: 200
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles, crystal]
  sampling.series_every: 40000
  snapshots.every_collisions: 0
  snapshots.every_seconds: 600
