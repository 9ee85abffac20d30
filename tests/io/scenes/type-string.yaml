particles:
  count: many
