particles:
  area_fraction: .nan
