name: a
particles: {count: 10
