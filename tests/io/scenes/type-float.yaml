particles: {count: 1024.5}
