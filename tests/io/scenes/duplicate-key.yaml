particles:
  count: 10
  count: 20
