# fig6.yaml - the paper's Fig. 6: pressure and viscosity functions f_p = p/(rho T)
# and f_mu = mu/(rho sigma sqrt T) against nu at e = 0.7, up to pi/4 (0.785),
# compared with kinetic theory.  N = 1024, 1000 + 15000 collisions per disk.
#   granflow-sweep run etc/granflow/sweeps/fig6.yaml --out sweeps/fig6
#   granflow-sweep figures sweeps/fig6
name: fig6
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.7]
  particles.area_fraction:
    - {from: 0.05, to: 0.75, step: 0.05}
    - 0.775
    - 0.785
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
  snapshots.every_seconds: 300
