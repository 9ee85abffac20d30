# crystal-map-claim-e099.yaml - nearly elastic cells at N = 1024: nu in
# {0.8, 0.75}, e = 0.99, t_c = 1e-4, 3 seeds, to t = 1000 or a crystal held
# for 200.  From the lattice start these read crystal from t < 1 (the start
# never melted); from the dense fluid start they test whether the nearly
# elastic sheared fluid crystallizes (docs/crystal.md).
#   nice -n 15 granflow-sweep run etc/granflow/sweeps/crystal-map-claim-e099.yaml --out /work/crystal-runs/claim-e099 --jobs 1
name: crystal-map-claim-e099
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [1024]
  collisions.tc_time: [1.0e-4]
  particles.area_fraction: [0.8, 0.75]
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
