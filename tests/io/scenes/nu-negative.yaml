particles:
  area_fraction: -0.1
