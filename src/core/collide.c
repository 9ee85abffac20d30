/* collide.c - the binary collision rule of smooth inelastic disks. */
#include <math.h>
#include "collide.h"

int collide_pair(double dx, double dy, double wx, double wy, double e,
		 double *v1x, double *v1y, double *v2x, double *v2y, collide_result *ret)
{
	/* approaching iff b = (r2 - r1).(c2 - c1) < 0, decided with exactly the
	 * arithmetic of the prediction, so a grazing pair the prediction calls
	 * approaching is never refused here by round-off (and re-predicted forever) */
	double b = dx * wx + dy * wy;
	if (!(b < 0.0))
		return 1;
	double d = sqrt(dx * dx + dy * dy);
	double kx = -dx / d, ky = -dy / d;
	double kc = -b / d;
	double J = 0.5 * (1.0 + e) * kc;
	double jx = J * kx, jy = J * ky;
	*v1x += jx;
	*v1y += jy;
	*v2x -= jx;
	*v2y -= jy;
	ret->kx = kx;
	ret->ky = ky;
	ret->kc = kc;
	ret->J = J;
	ret->dE = 0.25 * (1.0 - e * e) * kc * kc;
	ret->dist = d;
	return 0;
}
