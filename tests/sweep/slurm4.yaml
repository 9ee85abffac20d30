# slurm4.yaml - the 4-point sweep of tests/sweep/test-slurm.sh: N = 256, 300 + 100000
# collisions per disk (~15 s a point on an idle machine at 1.8e6 collisions/s), long
# enough to be signalled while it runs.
name: slurm4
base: ../../etc/granflow/scenes/usf-nu0.50-e0.70.yaml
axes:
  particles.area_fraction: [0.6, 0.75]
  collisions.restitution: [0.7, 0.9]
set:
  particles.count: 256
  run.equilibrate: 300
  run.measure: 100000
  run.target_error: {}
  snapshots.every_seconds: 1
  observables: [temperature, shear_rate, stress, collision_angles]
