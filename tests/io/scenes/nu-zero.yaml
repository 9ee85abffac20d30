
particles: {area_fraction: 0}
