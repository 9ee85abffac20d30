# snapshots: exact continuation, keep rule, damaged files and failed writes.
test_snapshot = executable('test-snapshot', 'test-snapshot.c',
  dependencies : [io_dep])
# argument: the directory of the committed fixtures (v1-n64.h5, v2-n64.h5, v3-n64.h5,
# v3-hist-n64.h5, v4-hist-n64.h5, v5-lists-n64.h5, v6-wide-n64.h5)
# LSAN_OPTIONS: leaks inside HDF5 on damaged files are HDF5's (lsan-hdf5.supp).
test('snapshot', test_snapshot, suite : 'io', timeout : 300,
  args : [meson.current_source_dir() / 'fixtures'],
  env : ['LSAN_OPTIONS=suppressions=' + meson.current_source_dir() / 'lsan-hdf5.supp'])

# issue 10, compressed (suite daemon: it runs granflowd, too slow for the
# sanitizer job's io suite): 10^7 collisions with a dense series, snapshot size
# flat, and the series store bitwise the uninterrupted run's after resumes.
test('longrun', find_program('bash'),
  args : [files('test-longrun.sh'), granflowd.full_path()],
  depends : granflowd,
  suite : 'daemon',
  timeout : 600)
