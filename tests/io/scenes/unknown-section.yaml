name: a
foo: 1
