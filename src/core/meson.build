# The physics core: libm and GSL only, no I/O.  Core tests link it alone, so
# an I/O include here breaks the build.
core_sources = files(
  'calendar.c',
  'collide.c',
  'engine.c',         # the event loop; includes engine_predict-inl.h
  'engine_cells.c',
  'engine_nlist.c',    # neighbour lists (dense unsheared scenes)
  'engine_new.c',
  'engine_query.c',
  'engine_state.c',
  'init.c',
  'scene.c',
  'stats.c',
  'structure.c',        # the pair search, g(r), psi6
  'structure_profiles.c', # psi6 summaries, orientation, profiles, crystal status, C(theta) theory
  'run.c',
  'run_series.c',
  'run_report.c',
  'hist.c',
  'run_state.c',
  'state.c',
  'branch.c',
  'table.c',
  # the observe layer (src/observe/observe.h): one file per observable
  '../observe/registry.c',
  '../observe/temperature.c',
  '../observe/stress.c',
  '../observe/shear_rate.c',
  '../observe/angles.c',
  '../observe/local_flow.c',
  '../observe/pair_distribution.c',
  '../observe/crystal.c',
)
# -ffp-contract=off: no fused multiply-add, so the results do not depend on
# the instruction set chosen below (meson.options, -Dcpu=...).
core_args = ['-ffp-contract=off', '-fno-math-errno']
cpu = get_option('cpu')
if cpu == 'auto'
  v3_runs = host_machine.cpu_family() == 'x86_64' and not meson.is_cross_build() \
    and cc.has_argument('-march=x86-64-v3') and cc.run('''
      int main(void) { __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi2") ? 0 : 1; }''',
      name : 'build machine runs x86-64-v3').returncode() == 0
  cpu = v3_runs ? 'x86-64-v3' : 'generic'
endif
if cpu != 'generic'
  core_args += '-march=' + cpu
else
  # the 32-byte vectors of src/core/vec4.h are passed in memory without AVX
  # and GCC warns that this ABI differs from an AVX build's (-Wpsabi); every
  # function that takes them is static, so no call crosses the two ABIs
  core_args += cc.get_supported_arguments('-Wno-psabi')
endif
message('physics core instruction set: ' + cpu)
core_lib = static_library('granflow_core', core_sources,
  include_directories : inc,
  dependencies : [m_dep, gsl_dep],
  c_args : core_args)
core_dep = declare_dependency(link_with : core_lib, include_directories : inc,
  dependencies : [m_dep, gsl_dep])
