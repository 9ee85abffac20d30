observables: [stress, stress]
