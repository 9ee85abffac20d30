# crystal-map-fill-n4096-nu075.yaml - the map's N = 4096, nu = 0.75, e = 0.7
# cells (no claim sweep ran them), both TC times, 3 seeds, to t = 1000 or a
# crystal held for 200 strain units.
#   granflow-sweep run etc/granflow/sweeps/crystal-map-fill-n4096-nu075.yaml --out /work/crystal-runs/fill-n4096-nu075 --jobs 2
name: crystal-map-fill-n4096-nu075
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [4096]
  collisions.tc_time: [1.0e-4, 1.0e-6]
  particles.area_fraction: [0.75]
  collisions.restitution: [0.7]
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
