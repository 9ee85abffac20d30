# nubar-size-e0.90.yaml - does the zero nu_bar of N1 at e = 0.90 depend on the
# system size?  (issue 12 item 4; the paper ran N = 1024 and 4096.)  N = 256
# and 4096 at three densities around the N = 1024 zero (nubar-e0.9-0.95.yaml gives
# N = 1024), 3 replicas each, 500 + 4000 collisions per disk: N1's scatter
# falls as 1/sqrt(N x collisions per disk), so N = 4096 at 4000 is as precise
# as N = 1024 at 16000.  nu_bar from a linear fit (docs/physics.md).
#   granflow-sweep run etc/granflow/sweeps/nubar-size-e0.90.yaml --out sweeps/nubar-size-e0.90
name: nubar-size-e0.90
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.9]
  particles.count: [256, 4096]
  particles.area_fraction: [0.67, 0.685, 0.70]
replicas: 3
set:
  run.equilibrate: 500
  run.measure: 4000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
snapshots_after_done: none
