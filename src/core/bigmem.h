/* bigmem.h - allocation of the large per-disk arrays.
 *
 * Above a few MB the engine's random accesses (a neighbour's record, a
 * calendar entry) miss the TLB as often as the cache: such arrays are
 * aligned to 2 MB and offered to the kernel for transparent huge pages
 * (Linux madvise; a no-op elsewhere or when refused).  Free with free().
 */
#ifndef GF_BIGMEM_H
#define GF_BIGMEM_H

#include <stdlib.h>
#include <sys/mman.h>

#define BIGMEM_HUGE (2u << 20)

static inline void *big_alloc(size_t bytes)
{
	size_t align = bytes >= 4 * (size_t)BIGMEM_HUGE ? BIGMEM_HUGE : 64;
	size_t size = (bytes + align - 1) / align * align;
	void *p = aligned_alloc(align, size ? size : align);
#ifdef MADV_HUGEPAGE
	/* only the whole huge pages of what is asked for: the partly used last
	 * one, as a huge page, would be resident in full once touched (up to
	 * 2 MB per array, ~5 bytes per disk at N = 10^6 over the engine's four) */
	size_t whole = bytes / BIGMEM_HUGE * BIGMEM_HUGE;
	if (p && align == BIGMEM_HUGE && whole > 0)
		(void)madvise(p, whole, MADV_HUGEPAGE);
#endif
	return p;
}

/* A prefetch hint that the compiler keeps: GCC counts __builtin_prefetch
 * as free of side effects, so a function that only prefetches is "pure"
 * and a call to it, its result unused, is deleted (GCC 12 dropped every
 * call of engine.c's list-mode prefetch stage that way: the calls were
 * in the source, not in the binary).  A volatile asm is never deleted.
 * Only a hint: any address (no fault, nothing read). */
static inline void big_prefetch(const void *p)
{
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
	__asm__ volatile("prefetcht0 %0" : : "m"(*(const char *)p));
#else
	__builtin_prefetch(p);
#endif
}

#endif
