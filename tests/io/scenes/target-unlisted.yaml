observables: [temperature]
run:
  target_error: {N1: 0.01}
