observables: [stress]
run: {stop_after_crystal: 200}
