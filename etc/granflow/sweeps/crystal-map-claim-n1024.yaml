# crystal-map-claim-n1024.yaml - the part of the crystallization map
# (crystal-map.yaml) that tests the paper's N = 1024 claims at nu = 0.8:
# e = 0.7 no crystal (section III.C), e = 0.9 a band formed by t ~ 76.
# t_c = 1e-4, 3 seeds, to t = 1000 or a crystal held for 200 strain units.
# The start is the dense fluid start (docs/crystal.md, "The dense fluid start").
#   nice -n 15 granflow-sweep run etc/granflow/sweeps/crystal-map-claim-n1024.yaml --out /work/crystal-runs/claim-n1024 --jobs 1
name: crystal-map-claim-n1024
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [1024]
  collisions.tc_time: [1.0e-4]
  particles.area_fraction: [0.8]
  collisions.restitution: [0.7, 0.9]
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
