# crystal-map-quick.yaml - a small crystallization map for a smoke test
# (tests/sweep/test-crystal-map.sh; about a minute of CPU): N = 256,
# nu in {0.75, 0.8} x e in {0.7, 0.9}, t_c = 1e-6, 3 seeds, each to t = 200
# or until its crystal has held for 10 strain units.  Which runs crystallize,
# and when, is a property of each trajectory: to t = 40 (before session 8)
# one of the three nu = 0.8, e = 0.9 runs held a crystal, and after the
# session's engine changes none did; to t = 200 all three stop on the
# crystal (onsets 32, 61, 121) and the other nine run to the end.
#   granflow-sweep run etc/granflow/sweeps/crystal-map-quick.yaml --out sweeps/crystal-map-quick
#   granflow-sweep figures sweeps/crystal-map-quick
name: crystal-map-quick
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.area_fraction: [0.8, 0.75]
  collisions.restitution: [0.7, 0.9]
replicas: 3
snapshots_after_done: none
set:
  particles.count: 256
  particles.init: random
  collisions.tc_time: 1.0e-6
  run.equilibrate: 200
  run.measure: 0
  run.until_time: 200
  run.stop_after_crystal: 10
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles, crystal]
  sampling.series_every: 4000
  snapshots.every_collisions: 0
