/*
 * bench_timing.h -- what the C benchmarks share: a monotonic clock in ns and a comparison for
 * qsort of doubles (medians). Include after defining _POSIX_C_SOURCE 199309L.
 */
#ifndef BENCH_TIMING_H
#define BENCH_TIMING_H

#include <time.h>

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#endif /* BENCH_TIMING_H */
