# Scene loading, validation, --set and format (fixtures in scenes/).
test_scene = executable('test-scene', 'test-scene.c', dependencies : [io_dep])
test('scene', test_scene, args : [meson.current_source_dir() / 'scenes'], suite : 'io')

# The series store after a failed append (file size limit): every point once.
test_store = executable('test-store', 'test-store.c', dependencies : [io_dep])
test('store', test_store, suite : 'io')
