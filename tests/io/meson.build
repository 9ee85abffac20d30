# Scene loading, validation, --set and format (fixtures in scenes/).
test_scene = executable('test-scene', 'test-scene.c', dependencies : [io_dep])
test('scene', test_scene, args : [meson.current_source_dir() / 'scenes'], suite : 'io')
