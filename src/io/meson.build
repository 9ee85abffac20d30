# I/O around the core: the only files that include yaml.h or hdf5.h.
io_sources = files(
  'scene_yaml.c',
  'results_h5.c',
  'h5util.c',
  'h5util_read.c',
  'snapshot_h5.c',
  'snapshot_read.c',
  'store_h5.c',
)
io_lib = static_library('granflow_io', io_sources,
  include_directories : inc,
  dependencies : [core_dep, yaml_dep, hdf5_dep])
io_dep = declare_dependency(link_with : io_lib, include_directories : inc,
  dependencies : [core_dep, yaml_dep, hdf5_dep])
