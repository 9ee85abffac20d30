# Physics validation against independent references (REFERENCES.md).
foreach t : ['equilibrium', 'haff', 'shear', 'dense', 'structure-eq', 'replicas']
  exe = executable('test-' + t, 'test-' + t + '.c', dependencies : [core_dep])
  test(t, exe, suite : 'physics', timeout : 600)
endforeach
