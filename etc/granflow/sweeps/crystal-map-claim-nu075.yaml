# crystal-map-claim-nu075.yaml - the paper's claim at nu = 0.75, N = 4096:
# a crystal at e = 0.99, homogeneous flow at e = 0.9.  t_c = 1e-4, 3 seeds,
# to t = 400 (not 1000: the CPU budget of session 4) or a crystal held for
# 200 strain units.  The start is the dense fluid start (docs/crystal.md).
#   nice -n 15 granflow-sweep run etc/granflow/sweeps/crystal-map-claim-nu075.yaml --out /work/crystal-runs/claim-nu075 --jobs 1
name: crystal-map-claim-nu075
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [4096]
  collisions.tc_time: [1.0e-4]
  particles.area_fraction: [0.75]
  collisions.restitution: [0.99, 0.9]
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
