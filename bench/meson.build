# Benchmarks and the stress-test helper: engine API only (core_dep), not installed.
# scripts/bench runs `bench`; scripts/stress runs `stress_check` beside granflowd.
bench = executable('bench', 'bench.c',
  dependencies : [core_dep],
  install : false)
stress_check = executable('stress_check', 'stress-check.c',
  dependencies : [core_dep],
  install : false)
# scripts/bench-socket runs `socket_load`: 50 control clients in one poll loop.
socket_load = executable('socket_load', 'socket-load.c',
  install : false)
# start-check: creation time of the start, and its effect on equilibrated results.
start_check = executable('start_check', 'start-check.c',
  dependencies : [core_dep],
  install : false)
# nlist-check: neighbour lists against cells, Z and the collision frequency over seeds.
nlist_check = executable('nlist_check', 'nlist-check.c',
  dependencies : [core_dep], include_directories : include_directories('../src/core'),
  install : false)
