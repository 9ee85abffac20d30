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
