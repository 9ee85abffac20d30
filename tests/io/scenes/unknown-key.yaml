particles:
  count: 10
  cout: 5
