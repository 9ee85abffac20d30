# The physics core: libm and GSL only, no I/O.  Core tests link it alone, so
# an I/O include here breaks the build.
core_sources = files(
  'calendar.c',
  'collide.c',
  'engine.c',
  'init.c',
  'scene.c',
  'stats.c',
  'structure.c',
  'run.c',
)
core_lib = static_library('granflow_core', core_sources,
  include_directories : inc,
  dependencies : [m_dep, gsl_dep],
  c_args : ['-ffp-contract=off'])
core_dep = declare_dependency(link_with : core_lib, include_directories : inc,
  dependencies : [m_dep, gsl_dep])
