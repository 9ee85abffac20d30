# granflowctl's command line: options after the command, one-line usage
# errors, --version, permission denied vs no daemon, --instance, granflowd
# --group-access, and `summary RESULTS.h5` (tests/client/test-ctl.sh).
test('ctl', find_program('bash'),
  args : [files('test-ctl.sh'), granflowd.full_path(), granflowctl.full_path()],
  depends : [granflowd, granflowctl],
  suite : 'client',
  timeout : 120)

# meson install into a temporary DESTDIR: programs, unit, sysusers file,
# scenes, sweeps, man pages; every program's --version is the project's.
test('install', find_program('bash'),
  args : [files('test-install.sh'), meson.project_build_root(), meson.project_version()],
  depends : [granflowd, granflowctl],
  suite : 'client',
  timeout : 120)
