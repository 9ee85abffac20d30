project('granflow', 'c',
  version : '0.1.0',
  license : 'MIT',
  meson_version : '>= 0.63',
  default_options : ['c_std=gnu11', 'warning_level=2', 'buildtype=release',
                     'b_ndebug=false'])

cc = meson.get_compiler('c')
add_project_arguments('-D_GNU_SOURCE', '-Wshadow', '-Wno-unused-parameter',
  language : 'c')

m_dep = cc.find_library('m', required : true)
gsl_dep = dependency('gsl')
yaml_dep = dependency('yaml-0.1')
hdf5_dep = dependency('hdf5', language : 'c')
jansson_dep = dependency('jansson')
systemd_dep = dependency('libsystemd', required : false)

inc = include_directories('include')

subdir('src/core')
subdir('src/io')
subdir('src/daemon')
subdir('src/client')
subdir('bench')

# The unit, with the installed paths: ExecStart runs bindir/granflowd on
# sysconfdir/granflow/scenes/%i.yaml (prefix /usr: /usr/bin, /etc; the
# default /usr/local: /usr/local/bin, /usr/local/etc).  tests/daemon verifies it.
prefix = get_option('prefix')
sysusersdir = prefix / 'lib' / 'sysusers.d'
unit_conf = configuration_data()
unit_conf.set('BINDIR', prefix / get_option('bindir'))
unit_conf.set('SCENEDIR', prefix / get_option('sysconfdir') / 'granflow' / 'scenes')
unit_conf.set('SYSUSERSDIR', sysusersdir)
granflowd_unit = configure_file(input : 'systemd/granflowd@.service.in',
  output : 'granflowd@.service',
  configuration : unit_conf,
  install_dir : prefix / 'lib' / 'systemd' / 'system')
# the user and group granflow the unit runs as (systemd-sysusers creates them)
install_data('systemd/granflow.sysusers', rename : 'granflow.conf', install_dir : sysusersdir)

# The Python tools: granflow-plot is one file; granflow-sweep finds its
# package granflow_sweep beside itself (the source tree) or in
# $datadir/granflow/python (installed).
install_data('scripts/granflow-sweep', 'scripts/granflow-plot',
  install_dir : get_option('bindir'), install_mode : 'rwxr-xr-x')
install_subdir('scripts/granflow_sweep',
  install_dir : get_option('datadir') / 'granflow' / 'python',
  exclude_directories : ['__pycache__'])
install_subdir('etc/granflow/sweeps', install_dir : get_option('sysconfdir') / 'granflow')

# Man pages from scdoc sources (docs/man/*.scd).
subdir('docs/man')

subdir('tests')

install_subdir('etc/granflow/scenes', install_dir : get_option('sysconfdir') / 'granflow')
