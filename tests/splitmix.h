/* splitmix.h - a small generator for the tests: one 64-bit state, a fixed
 * stream per seed (Steele, Lea & Flood's splitmix64 finaliser), so random
 * test inputs are the same on every machine. */
#ifndef GF_TEST_SPLITMIX_H
#define GF_TEST_SPLITMIX_H
#include <stdint.h>

static inline uint64_t splitmix64(uint64_t *state)
{
	uint64_t z = (*state += 0x9e3779b97f4a7c15u);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
	return z ^ (z >> 31);
}

/* Uniform on [0, 1): the top 53 bits. */
static inline double splitmix_uniform(uint64_t *state)
{
	return (double)(splitmix64(state) >> 11) * 0x1p-53;
}
#endif
