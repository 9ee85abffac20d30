granflowd = executable('granflowd', 'main.c',
  dependencies : [io_dep],
  install : true)
