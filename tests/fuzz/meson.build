# libFuzzer harnesses (fuzz/, built by scripts/fuzz with clang, not meson),
# 20 s each.  A finding, or clang/libFuzzer missing (scripts/packages.txt
# installs them), fails the test.  Corpus and artifacts go to the build dir.
fuzz_script = files('../../scripts/fuzz')
foreach t : ['scene', 'protocol']
  test('fuzz-' + t, find_program('bash'),
    args : [fuzz_script, t, '20'],
    env : {'FUZZ_DIR' : meson.current_build_dir()},
    suite : 'fuzz',
    timeout : 180)
endforeach
