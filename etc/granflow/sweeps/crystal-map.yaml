# crystal-map.yaml - the crystallization map of issue 12 item 3 (Alam & Luding
# 2003, section III.C: at nu = 0.8, e = 0.7 a crystal for N = 4096, not for
# 1024; at nu = 0.75, N = 4096 a crystal at e = 0.99, homogeneous flow at
# e = 0.9).  nu in {0.75, 0.8} x e in {0.7, 0.9, 0.99} x N in {1024, 4096} x
# t_c in {1e-6, 1e-4} (the paper does not give its t_c), 3 seeds each: 72
# runs, each to t = 1000 (run.until_time) or until its crystal has held for
# 200 strain units since its onset (run.stop_after_crystal), whichever comes
# first.  N is the slowest axis, so the cheap N = 1024 cells run first.
# Cost: docs/crystal.md, "Crystallization map" (hours of CPU per N = 4096 run;
# resumable: the same command continues it).
#   nice -n 19 granflow-sweep run etc/granflow/sweeps/crystal-map.yaml --out /work/cmap-run --jobs 1
#   granflow-sweep figures /work/cmap-run      # crystal_map.png, crystal_map.csv
name: crystal-map
base: ../scenes/crystal-nu0.80-e0.90-n1024.yaml
axes:
  particles.count: [1024, 4096]
  collisions.tc_time: [1.0e-4, 1.0e-6]
  particles.area_fraction: [0.8, 0.75]
  collisions.restitution: [0.7, 0.9, 0.99]
replicas: 3
snapshots_after_done: last
set:
  particles.init: random
  run.equilibrate: 1000             # collisions per disk (t ~ 2-6) not in the averages
  run.measure: 0                    # no collision limit: the run ends by time or crystal
  run.until_time: 1000
  run.stop_after_crystal: 200
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles, crystal]
  sampling.series_every: 40000      # T(t), gamma_cal(t): a point every ~0.1-0.4 strain units
  snapshots.every_collisions: 0     # snapshots by wall clock only
  snapshots.every_seconds: 600
