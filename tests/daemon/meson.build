# granflowd command line: help, --check, bad input (exit 2), a short real run,
# reproducibility, I/O failure (exit 3).
test('cli', find_program('bash'),
  args : [files('test-cli.sh'), granflowd.full_path()],
  depends : granflowd,
  suite : 'daemon',
  timeout : 120)

# The stiff/extreme matrix, quick variant (scripts/stress --quick).
test('stress-quick', find_program('bash'),
  args : [files('../../scripts/stress'), '--quick', '--build', meson.project_build_root()],
  depends : [granflowd, stress_check],
  suite : 'physics',
  timeout : 300)

# granflowd as a service: control protocol, granflowctl, checkpoint/SIGUSR1,
# exact continuation after stop, SIGTERM and repeated kill -9, and
# systemd-analyze verify of the unit (tests/daemon/test-service.sh).
test('service', find_program('bash'),
  args : [files('test-service.sh'), granflowd.full_path(), granflowctl.full_path(),
          granflowd_unit],
  depends : [granflowd, granflowctl],
  suite : 'daemon',
  timeout : 300)

# The control socket's incremental `series` reply: byte-identical to the
# whole reply, consistent while the series changes, other clients served
# meanwhile (tests/daemon/test-control.c, control.c and control_cmds.c compiled in).
test_control = executable('test-control', 'test-control.c', '../../src/daemon/control.c',
  '../../src/daemon/control_cmds.c',
  include_directories : include_directories('../../src/daemon'),
  dependencies : [io_dep, jansson_dep])
test('control', test_control, suite : 'daemon', timeout : 60)

# Issue 10's breaks, one check each: second daemon refused, modes, stale
# temporaries, SIGHUP/SIGQUIT/SIGALRM/SIGUSR2, FIFO/directory/foreign
# snapshots, replies under a series loop (tests/daemon/test-reliability.sh).
test('reliability', find_program('bash'),
  args : [files('test-reliability.sh'), granflowd.full_path(), granflowctl.full_path()],
  depends : [granflowd, granflowctl],
  suite : 'daemon',
  timeout : 300)

# scripts/soak --quick: N = 1024, 10^7 collisions, snapshots every second,
# 4 kill -9 with --resume latest; digest and results equal the uninterrupted
# run's, RSS flat.
test('soak-quick', find_program('bash'),
  args : [files('../../scripts/soak'), '--quick', '--build', meson.project_build_root()],
  depends : [granflowd],
  suite : 'daemon',
  timeout : 600)

# The service issue (#11): extend on --resume (digest of run 100 + extend to
# 200 = run 200), branch with --from, the live results.h5, log lines, the
# summary from a running daemon, units (tests/daemon/test-extend.sh).
test('extend', find_program('bash'),
  args : [files('test-extend.sh'), granflowd.full_path(), granflowctl.full_path(),
          files('../../scripts/granflow-plot')],
  depends : [granflowd, granflowctl],
  suite : 'daemon',
  timeout : 120)
# get NAME and series NAME for every average (issue 11 item 4): block
# values, bounded, the errors (tests/daemon/test-averages.sh).
test('averages', find_program('bash'),
  args : [files('test-averages.sh'), granflowd.full_path(), granflowctl.full_path()],
  depends : [granflowd, granflowctl],
  suite : 'daemon',
  timeout : 120)

# kill -9 inside series store writes (an LD_PRELOAD shim SIGKILLs granflowd
# at a random write, fsync, truncate or rename of the store, whole, torn or
# skipped), resumed again and again: digest, results.h5 and series.h5 bitwise
# the uninterrupted run's; a store damaged from outside is rebuilt or said
# lost, never a crash (tests/daemon/test-longrun-kill.sh).
killshim = shared_module('killshim', 'killshim.c',
  dependencies : cc.find_library('dl', required : false),
  override_options : ['b_sanitize=none'])
test('longrun-kill', find_program('bash'),
  args : [files('test-longrun-kill.sh'), granflowd.full_path(), killshim.full_path()],
  depends : [granflowd, killshim],
  suite : 'daemon',
  timeout : 600)
