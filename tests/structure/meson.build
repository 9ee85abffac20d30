# Structure observables: g(r), psi6, profiles, crystal status, C(theta) theory.
test_structure = executable('test-structure', 'test-structure.c', dependencies : [core_dep])
test('structure', test_structure, suite : 'unit')
