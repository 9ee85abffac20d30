/* branch.h - the engine side of a branch (branch.c), for run.c. */
#ifndef GF_BRANCH_H
#define GF_BRANCH_H

#include <stddef.h>
#include "granflow/granflow.h"

/* Give a loaded engine the dynamics of cfg (restitution, TC time, shear
 * rate, seed, accumulators; N and area fraction stay; collision observers
 * detached) and a
 * fresh count: collisions 0, the clock at the parent's Lees-Edwards offset
 * (branch.c says why).  Positions and velocities are kept.  0, -EINVAL
 * (shear switched on or off, a failed engine), -ENOMEM; err says which. */
int engine_branch(gf_engine *e, const gf_engine_config *cfg, char *err, size_t errlen);

#endif
