collisions: {restitution: -0.01}
