run:
  target_error:
    N1: 0.01
    N2: 0.01
