observables: [temperature,
  entropy]
