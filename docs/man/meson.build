# Man pages: scdoc(1) sources, built into build/docs/man and installed in
# $mandir.  scdoc is in scripts/packages.txt; without it the pages are not
# built (a message says so) and everything else still is.
scdoc = find_program('scdoc', required : get_option('man'))
man_pages = [
  ['granflowd', '1'],
  ['granflowctl', '1'],
  ['granflow-sweep', '1'],
  ['granflow-plot', '1'],
  ['granflow-scene', '5'],
]
if scdoc.found()
  foreach p : man_pages
    custom_target(p[0] + '.' + p[1],
      input : p[0] + '.' + p[1] + '.scd',
      output : p[0] + '.' + p[1],
      command : scdoc,
      feed : true,
      capture : true,
      build_by_default : true,
      install : true,
      install_dir : get_option('mandir') / ('man' + p[1]))
  endforeach
endif
