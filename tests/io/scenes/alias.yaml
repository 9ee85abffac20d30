run:
  seed: &s 5
  equilibrate: *s
