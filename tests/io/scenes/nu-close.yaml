particles:
  count: 64
  area_fraction: 0.9069
