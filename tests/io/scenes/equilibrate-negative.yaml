run:
  seed: 1
  equilibrate: -5
