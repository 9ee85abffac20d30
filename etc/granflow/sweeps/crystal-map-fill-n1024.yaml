# crystal-map-fill-n1024.yaml - the N = 1024 cells of the crystallization map
# (crystal-map.yaml) that the claim sweeps leave out: nu = 0.75 at
# e = 0.7, 0.9, 0.99 for both TC times (the t_c = 1e-4, e = 0.99 cell repeats
# crystal-map-claim-e099's with this code), 3 seeds, to t = 1000 or a crystal
# held for 200 strain units; nu = 0.8, e = 0.99, t_c = 1e-6 is
# crystal-map-fill-n1024-e099.yaml.
#   granflow-sweep run etc/granflow/sweeps/crystal-map-fill-n1024.yaml --out /work/crystal-runs/fill-n1024 --jobs 2
name: crystal-map-fill-n1024
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [1024]
  collisions.tc_time: [1.0e-4, 1.0e-6]
  particles.area_fraction: [0.75]
  collisions.restitution: [0.7, 0.9, 0.99]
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
