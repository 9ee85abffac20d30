# results.h5 writer: layout, values and error paths; binned observables from a short run.
test_results = executable('test-results', 'test-results.c',
  dependencies : [io_dep])
test('results', test_results, suite : 'io')
