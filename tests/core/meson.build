# Unit tests of the pure core: they link libgranflow_core alone.
core_test_inc = include_directories('../../src/core')
foreach t : ['collide', 'lees-edwards', 'calendar', 'engine', 'state', 'start', 'observe', 'hist']
  exe = executable('test-' + t, 'test-' + t + '.c',
    dependencies : [core_dep], include_directories : core_test_inc)
  test(t, exe, suite : 'unit', timeout : 300)
endforeach
