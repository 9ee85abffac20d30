# granflowctl: the control client (include/granflow/protocol.h).
granflowctl = executable('granflowctl', 'granflowctl.c',
  include_directories : inc,
  dependencies : [jansson_dep],
  install : true)
