# Unit tests of the pure core: they link libgranflow_core alone.
core_test_inc = include_directories('../../src/core')
foreach t : ['collide', 'lees-edwards', 'calendar', 'engine', 'state', 'start', 'observe', 'hist', 'scan']
  exe = executable('test-' + t, 'test-' + t + '.c',
    dependencies : [core_dep], include_directories : core_test_inc)
  # the brute-force engine test takes 90-270 s on 2 loaded cores: room to spare
  test(t, exe, suite : 'unit', timeout : t == 'engine' ? 600 : 300)
  if t == 'engine'
    # neighbour lists under shear against the brute force: its own test
    test('engine-sheared-lists', exe, args : ['sheared-lists'], suite : 'unit', timeout : 600)
    # the compact neighbour-list storage: a model, and compact = wide (int32) lists
    test('engine-lists-storage', exe, args : ['lists-storage'], suite : 'unit', timeout : 300)
    # the large-N event loop (prefetching, a longer near run) = the plain one, bitwise
    test('engine-prefetch', exe, args : ['prefetch'], suite : 'unit', timeout : 300)
  endif
endforeach
# the crossing roots, built with the core's instruction set and without it
test('crossing', executable('test-crossing', 'test-crossing.c', dependencies : [core_dep],
  include_directories : core_test_inc, c_args : core_args), suite : 'unit')
test('crossing-generic', executable('test-crossing-generic', 'test-crossing.c',
  dependencies : [core_dep], include_directories : core_test_inc), suite : 'unit')
# review: the calendar's near run kept ahead, adversarial keys, against a brute force
test('calendar-ahead', executable('test-calendar-ahead', 'test-calendar-ahead.c',
  dependencies : [core_dep], include_directories : core_test_inc), suite : 'unit')
# review: first_upcross2 on adversarial operands (any exponent, signed zeros, subnormals)
test('crossing-bits', executable('test-crossing-bits', 'test-crossing-bits.c', dependencies : [core_dep],
  include_directories : core_test_inc, c_args : core_args), suite : 'unit')
test('crossing-bits-generic', executable('test-crossing-bits-generic', 'test-crossing-bits.c',
  dependencies : [core_dep], include_directories : core_test_inc), suite : 'unit')
# review: C(theta)'s bins without atan2 for every nb up to 400 and some to 10^5, the batch path too
test('angles-nb', executable('test-angles-nb', 'test-angles-nb.c',
  dependencies : [core_dep], include_directories : core_test_inc), suite : 'unit')
# review: save, load and continue above PREFETCH_N (the pipeline, the near run kept ahead)
test('state-big', executable('test-state-big', 'test-state-big.c',
  dependencies : [core_dep], include_directories : core_test_inc), suite : 'unit', timeout : 300)
