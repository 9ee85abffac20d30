# nubar-e0.99.yaml - the zero nu_bar of N1 (and of N1_c) near e = 0.99 (issue 12
# item 4; the paper's Fig. 3): N = 1024, the paper's 1000 + 15000 collisions
# per disk, 6 replicas (seeds 1..6) at each density of a grid fine enough
# near the zero that nubar-locate.yaml found.  nu_bar and its error come from a
# linear fit of N1(nu) to the replica means (figures.py, fit_zero; docs/physics.md).
# At e = 0.99 N1 is small (dilute limit 1.0448 (1 - e^2) = 0.021) and its slope
# in nu is ~5 times smaller than at e = 0.95, so twice the replicas.
#   granflow-sweep run etc/granflow/sweeps/nubar-e0.99.yaml --out sweeps/nubar-e0.99
#   granflow-sweep figures sweeps/nubar-e0.99 sweeps/nubar-...    (fig3 from all of them)
name: nubar-e0.99
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.99]
  particles.area_fraction: {from: 0.56, to: 0.68, step: 0.02}
replicas: 6
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
snapshots_after_done: none
