# nubar-locate.yaml - where does N1 change sign?  A short scan (one seed,
# 300 + 2000 collisions per disk, N = 1024) at the restitutions whose zero
# the earlier sessions had not measured, to place the fine grids of
# nubar.yaml (issue 12 item 4).  N1's error here is ~0.003: enough to find
# the zero to ~0.01 where N1 is steep (e <= 0.95), not at e = 0.99.
#   granflow-sweep run etc/granflow/sweeps/nubar-locate.yaml --out sweeps/nubar-locate
name: nubar-locate
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3, 0.5, 0.8, 0.95]
  particles.area_fraction: [0.62, 0.66, 0.70, 0.74, 0.78, 0.82]
set:
  particles.count: 1024
  run.equilibrate: 300
  run.measure: 2000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
snapshots_after_done: none
