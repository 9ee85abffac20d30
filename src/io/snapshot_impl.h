/* snapshot_impl.h - what snapshot_h5.c (the writing side) and snapshot_read.c
 * (the loading side) share.  Internal to libgranflow_io.
 */
#ifndef GRANFLOW_IO_SNAPSHOT_IMPL_H
#define GRANFLOW_IO_SNAPSHOT_IMPL_H

#include <stddef.h>
#include <stdint.h>
#include <hdf5.h>

#include "granflow/state.h"

#define SCENE_MAX (1u << 20)    /* bytes of scene text, as gf_scene_load_string */

/* FNV-1a 64 over the state's fields (gf_state_checksum), then the scene text. */
uint64_t snapshot_checksum(const gf_state *state, const char *scene, size_t scene_len);
/* The in-memory HDF5 type of field type t (GF_FT_*). */
hid_t snap_mem_type(int t);
/* Open (creating it and its parents when `create`) the group of f. */
hid_t snap_open_field_group(hid_t file, const gf_field *f, int create);
/* Names of the snap-*.h5 entries of dir, sorted by name (= by age, oldest
 * first).  -errno of opendir, or -ENOMEM; free with snap_names_free. */
int snap_list(const char *dir, char ***ret_names, size_t *ret_n);
void snap_names_free(char **names, size_t n);
/* "<dir>/<name>" in a fresh buffer, or NULL. */
char *snap_path_join(const char *dir, const char *name);

#endif
