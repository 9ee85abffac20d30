# granflow-plot (scripts/granflow-plot, python3 with Debian's numpy, h5py,
# matplotlib): every picture from a short real run, PNG sizes from the IHDR.
plot_tool = files('../../scripts/granflow-plot')

test('plot', find_program('bash'),
  args : [files('test-plot.sh'), granflowd.full_path(), plot_tool],
  depends : granflowd,
  suite : 'plot',
  timeout : 300)
