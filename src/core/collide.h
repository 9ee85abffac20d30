/* collide.h - the binary collision rule of smooth inelastic disks (eqs. 1-2). */
#ifndef GF_COLLIDE_H
#define GF_COLLIDE_H

#include "granflow/granflow.h"

/* Result of one collision: the event the observers see (granflow.h), of
 * which collide_pair fills kx, ky, kc, J, dE and dist; the engine adds the
 * time, the pair and the TC flag. */
typedef gf_collision collide_result;

/* Collide disk 1 with disk 2, whose centre is at r2 - r1 = (dx, dy) and
 * whose velocity relative to disk 1 is c21 = (wx, wy) (both for the image of
 * disk 2 in contact).  Adds the impulse to v1 and subtracts it from v2 (the
 * disks' own velocities), so k . c'21 = -e k . c21 and momentum is exchanged
 * exactly.  Returns 0, or 1 if the pair is not approaching (nothing done). */
int collide_pair(double dx, double dy, double wx, double wy, double e,
		 double *v1x, double *v1y, double *v2x, double *v2y, collide_result *ret);

#endif
