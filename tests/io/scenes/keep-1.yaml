snapshots:
  keep: 1
