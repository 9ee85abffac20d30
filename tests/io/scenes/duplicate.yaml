particles: {count: 10}
shear: {rate: 1}
particles: {count: 20}
