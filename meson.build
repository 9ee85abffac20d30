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
subdir('tests')

install_subdir('etc/granflow/scenes', install_dir : get_option('sysconfdir') / 'granflow')
install_data('systemd/granflowd@.service',
  install_dir : get_option('prefix') / 'lib' / 'systemd' / 'system')
