# granflowd: start-up chain and loop (main.c), the command line (options.c),
# the state directory (statedir.c), snapshots, results and logs (output.c),
# and the control socket server (control.c; its commands in control_cmds.c).
# libsystemd is optional: without it sd_notify (READY, STATUS, WATCHDOG,
# STOPPING) is compiled out.
daemon_deps = [io_dep, jansson_dep]
daemon_args = []
if systemd_dep.found()
  daemon_deps += systemd_dep
  daemon_args += '-DGF_HAVE_SYSTEMD=1'
endif
granflowd = executable('granflowd', 'main.c', 'options.c', 'statedir.c', 'output.c',
  'control.c', 'control_cmds.c',
  dependencies : daemon_deps,
  c_args : daemon_args,
  install : true)
