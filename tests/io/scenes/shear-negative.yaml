shear:
  rate: -1.0
