# nubar-e0.3-strain.yaml - the zero nu_bar of N1 (and of N1_c) at e = 0.3
# (issue 12 item 4; the paper's Fig. 3) from runs whose length is set in
# strain.  Near the zero the dense, strongly inelastic flow makes 85-1500
# collisions per disk per unit strain, so the paper's 1000 + 15000 collisions
# per disk cover only 10-64/gamma, where T and N1 still wander
# (nubar-e0.3-0.5.yaml, session 4).  Here: 10000 collisions per disk of
# equilibration, then measured until t = 650/gamma (run.until_time;
# run.measure 0 = no collision limit).  650 because a trusted in-run error
# needs >= 40 decay times of the box's shear mode, tau_box = N/(16 pi mu) =
# 10-14/gamma at the lowest densities, i.e. >= 420-540/gamma measured
# (docs/errors.md).  N = 1024, 3 replicas (seeds 1..3) at each of five
# densities around the zero that nubar-locate.yaml and nubar-e0.3-0.5.yaml put
# near 0.75.  nu_bar and its error: fit_zero (figures.py; docs/physics.md).
# Session 5 ran the four lower densities (the densest, the dearest, is
# unfinished: the same command finishes it).
#   granflow-sweep run etc/granflow/sweeps/nubar-e0.3-strain.yaml --out sweeps/nubar-e0.3-strain --jobs 1
#   granflow-sweep figures sweeps/nubar-e0.3-strain sweeps/nubar-e0.7-0.8 ...   (fig3 from all of them)
name: nubar-e0.3-strain
base: ../scenes/usf-nu0.50-e0.70.yaml
axes:
  collisions.restitution: [0.3]
  particles.area_fraction: [0.72, 0.735, 0.75, 0.765, 0.78]
replicas: 3
set:
  particles.count: 1024
  run.equilibrate: 10000
  run.measure: 0
  run.until_time: 650
  run.target_error: {}
  observables: [temperature, shear_rate, stress]
snapshots_after_done: last
