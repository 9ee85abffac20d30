# nubar-e0.9-0.95.yaml - the zero nu_bar of N1 (and of N1_c) near e = 0.9, 0.95 (issue 12
# item 4; the paper's Fig. 3): N = 1024, the paper's 1000 + 15000 collisions
# per disk, 3 replicas (seeds 1..3) at each density of a grid fine enough
# near the zero that nubar-locate.yaml found.  nu_bar and its error come from a
# linear fit of N1(nu) to the replica means (figures.py, fit_zero; docs/physics.md).
#   granflow-sweep run etc/granflow/sweeps/nubar-e0.9-0.95.yaml --out sweeps/nubar-e0.9-0.95
#   granflow-sweep figures sweeps/nubar-e0.9-0.95 sweeps/nubar-...    (fig3 from all of them)
name: nubar-e0.9-0.95
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.9, 0.95]
  particles.area_fraction: [0.66, 0.67, 0.68, 0.69, 0.70]
replicas: 3
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
snapshots_after_done: none
