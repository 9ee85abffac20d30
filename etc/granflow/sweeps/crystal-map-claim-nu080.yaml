# crystal-map-claim-nu080.yaml - the N = 4096 half of the paper's claim at
# nu = 0.8, e = 0.7: a crystal for N = 4096 (not for 1024, see
# crystal-map-claim-n1024.yaml).  t_c = 1e-4, 3 seeds, to t = 400 (not 1000:
# the CPU budget of session 4, ~3 CPU minutes per seed) or a crystal held
# for 200 strain units.  The start is the dense fluid start (docs/crystal.md).
#   nice -n 15 granflow-sweep run etc/granflow/sweeps/crystal-map-claim-nu080.yaml --out /work/crystal-runs/claim-nu080 --jobs 1
name: crystal-map-claim-nu080
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [4096]
  collisions.tc_time: [1.0e-4]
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
