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
# meanwhile (tests/daemon/test-control.c, control.c compiled in).
test_control = executable('test-control', 'test-control.c', '../../src/daemon/control.c',
  include_directories : include_directories('../../src/daemon'),
  dependencies : [io_dep, jansson_dep])
test('control', test_control, suite : 'daemon', timeout : 60)
