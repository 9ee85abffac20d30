# fig9.yaml - the paper's Fig. 9: the mean collision angle theta_av on the upstream
# faces against nu for two restitution coefficients (the text quotes e = 0.7 and
# 0.9: theta_av ~ -45.16 and -45.04 degrees at nu_bar = 0.725 and 0.67), with the
# densities where N1 ~ 0 marked.  Needs the collision_angles observable.
# N = 1024, 1000 + 15000 collisions per disk: 26 points.
#   granflow-sweep run etc/granflow/sweeps/fig9.yaml --out sweeps/fig9
#   granflow-sweep figures sweeps/fig9
name: fig9
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.7, 0.9]
  particles.area_fraction: {from: 0.5, to: 0.8, step: 0.025}
set:
  particles.count: 1024
  run.equilibrate: 1000
  run.measure: 15000
  run.target_error: {}
  observables: [temperature, shear_rate, stress, collision_angles]
  snapshots.every_seconds: 300
