collisions: {tc_time: -1e-6}
