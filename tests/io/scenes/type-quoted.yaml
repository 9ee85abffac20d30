particles:
  count: "1024"
