# snapshots: exact continuation, keep rule, damaged files and failed writes.
test_snapshot = executable('test-snapshot', 'test-snapshot.c',
  dependencies : [io_dep])
test('snapshot', test_snapshot, suite : 'io', timeout : 300)
