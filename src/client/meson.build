# granflowctl: the control client (include/granflow/protocol.h) and the
# offline summary of a results file (summary.c, HDF5; gf_avg_name from the core).
granflowctl = executable('granflowctl', 'granflowctl.c', 'summary.c',
  include_directories : inc,
  dependencies : [jansson_dep, hdf5_dep, core_dep],
  install : true)
