test_stats = executable('test-stats', 'test-stats.c', dependencies : [core_dep])
test('stats', test_stats, suite : 'unit')
