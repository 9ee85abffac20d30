# snapshots: exact continuation, keep rule, damaged files and failed writes.
test_snapshot = executable('test-snapshot', 'test-snapshot.c',
  dependencies : [io_dep])
# argument: the directory of the committed fixtures (v1-n64.h5, v2-n64.h5)
test('snapshot', test_snapshot, suite : 'io', timeout : 300,
  args : [meson.current_source_dir() / 'fixtures'])

# issue 10, compressed: 10^7 collisions with a dense series, snapshot size
# flat, and the series store bitwise the uninterrupted run's after resumes.
test('longrun', find_program('bash'),
  args : [files('test-longrun.sh'), granflowd.full_path()],
  depends : granflowd,
  suite : 'io',
  timeout : 600)
