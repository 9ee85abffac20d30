# grad-dilute.yaml - the dilute inelastic shear flow against Grad's theory
# (scripts/granflow_sweep/theory.py, docs/crystal.md): nu = 0.05, N = 256 (a box
# of 11 mean free paths lambda = pi sigma/(8 sqrt 2 nu); larger dilute boxes
# form shear bands, REFERENCES sec. 4), 1000 + 20000 collisions per disk,
# 7 restitutions.  Seconds per point.
#   granflow-sweep run etc/granflow/sweeps/grad-dilute.yaml --out sweeps/grad-dilute
#   granflow-sweep figures sweeps/grad-dilute      (grad.png, grad.csv)
name: grad-dilute
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99]
  particles.area_fraction: [0.05]
set:
  particles.count: 256
  run.equilibrate: 1000
  run.measure: 20000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
