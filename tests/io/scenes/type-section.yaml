name: x
particles: [1, 2]
