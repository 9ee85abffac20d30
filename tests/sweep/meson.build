# granflow-sweep (scripts/granflow-sweep, python3 with Debian's yaml, h5py, numpy,
# matplotlib): a local 4-point sweep, skip on rerun, collect, figures, bad input,
# failures, SIGTERM and resume (suite sweep); the same through a real single-node
# Slurm started by the test as root (suite slurm; skipped without root or Slurm).
sweep_tool = files('../../scripts/granflow-sweep')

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
