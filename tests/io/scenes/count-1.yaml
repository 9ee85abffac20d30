particles:
  count: 1
