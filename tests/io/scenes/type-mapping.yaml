collisions:
  restitution: {value: 0.7}
