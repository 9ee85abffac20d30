# crystal-map-fill-n1024-e099.yaml - the map's N = 1024, nu = 0.8, e = 0.99
# cell at t_c = 1e-6 (crystal-map-claim-e099 ran it at t_c = 1e-4), 3 seeds,
# to t = 1000 or a crystal held for 200 strain units.
#   granflow-sweep run etc/granflow/sweeps/crystal-map-fill-n1024-e099.yaml --out /work/crystal-runs/fill-n1024-e099 --jobs 2
name: crystal-map-fill-n1024-e099
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [1024]
  collisions.tc_time: [1.0e-6]
  particles.area_fraction: [0.8]
  collisions.restitution: [0.99]
replicas: 3
snapshots_after_done: last
set:
  particles.init: random
  run.equilibrate: 1000
  run.measure: 0
  run.until_time: 1000
  run.stop_after_crystal: 200
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles, crystal]
  sampling.series_every: 40000
  snapshots.every_collisions: 0
  snapshots.every_seconds: 600
