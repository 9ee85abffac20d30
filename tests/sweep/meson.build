# granflow-sweep (scripts/granflow-sweep, python3 with Debian's yaml, h5py, numpy,
# matplotlib): a local 4-point sweep, skip on rerun, collect, figures, bad input,
# failures, SIGTERM and resume (suite sweep); the same through a real single-node
# Slurm started by the test as root (suite slurm; skipped without root or Slurm).
sweep_tool = files('../../scripts/granflow-sweep')
sweep_py = find_program('/usr/bin/python3', 'python3')

# the package's pure helpers (tests/sweep/test_units.py, python3 -m unittest)
test('sweep-units', sweep_py,
  args : ['-m', 'unittest', 'test_units'],
  workdir : meson.current_source_dir(),
  env : ['PYTHONPATH=' + meson.project_source_root() / 'scripts', 'PYTHONDONTWRITEBYTECODE=1'],
  suite : 'sweep',
  timeout : 120)

test('sweep-local', find_program('bash'),
  args : [files('test-local.sh'), granflowd.full_path(), sweep_tool, files('tiny.yaml')],
  depends : granflowd,
  suite : 'sweep',
  timeout : 600)

test('sweep-slurm', find_program('bash'),
  args : [files('test-slurm.sh'), granflowd.full_path(), sweep_tool, files('slurm4.yaml')],
  depends : granflowd,
  suite : 'slurm',
  is_parallel : false,
  timeout : 900)

# theory.py (Grad's dilute shear flow, the appendix's curves): python3 -m unittest
test('sweep-theory', find_program('python3'),
  args : ['-m', 'unittest', 'test_theory'],
  workdir : meson.current_source_dir(),
  suite : 'sweep')

# the quick crystallization map (etc/granflow/sweeps/crystal-map-quick.yaml) through the
# local pool; its crystal_map.csv recounted from the points' results.h5 and the early
# stop checked against each point's crystal-state series
test('sweep-crystal-map', find_program('bash'),
  args : [files('test-crystal-map.sh'), granflowd.full_path(), sweep_tool,
          files('../../etc/granflow/sweeps/crystal-map-quick.yaml')],
  depends : granflowd,
  suite : 'sweep',
  timeout : 600)
