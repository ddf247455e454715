/*
 * bench_core.c -- ns per lrt_impedance_torque() evaluation in a C loop.
 * Built and run by benchmarks/bench_core.py; prints one median per line.
 *   bench_core ITERATIONS REPEATS
 * The state changes every iteration and the torques feed a volatile sink, so
 * the compiler can neither hoist nor drop the call.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>

#include "bench_timing.h"

#include "lrt_impedance.h"

int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 1000000;
    const int repeats = argc > 2 ? atoi(argv[2]) : 7;
    lrt_controller c = {
        .leg = {.body_mass = 30.0, .mass_1 = 10.0, .length_1 = 1.0, .inertia_1 = 10.0,
                .mass_2 = 5.0, .length_2 = 0.5, .inertia_2 = 10.0, .gravity = 0.001},
        .gains = {.m_fx = 10.0, .m_fy = 10.0, .b_fx = 1000.0, .b_fy = 1000.0, .k_fx = 8.0, .k_fy = 8.0},
        .q_ref = {0.7068583470577035, 0.7068583470577035},
        .torque_limit = {1e4, 1e4}, .joint_min = {-1.6, 0.0}, .joint_max = {1.6, 2.6},
        .singular_sin_min = 0.05, .force_convention = LRT_FORCE_COMPRESS_UNDER_LOAD};
    volatile double sink = 0.0;
    double *times = malloc(sizeof(double) * (size_t)repeats);
    int r;
    if (times == NULL || lrt_controller_check(&c) != LRT_CONFIG_OK) return 1;
    for (r = 0; r < repeats; ++r) {
        lrt_joint_state s = {{0.70, 0.71}, {0.01, -0.02}};
        lrt_foot_force f = {424.3, 1.0};
        lrt_impedance_output out;
        long i;
        const double t0 = now_ns();
        for (i = 0; i < n; ++i) {
            s.q[0] += 1e-9;
            f.f_imp += 1e-6;
            lrt_impedance_torque(&c, &s, &f, &out);
            sink += out.tau[0] + out.tau[1];
        }
        times[r] = (now_ns() - t0) / (double)n;
    }
    qsort(times, (size_t)repeats, sizeof(double), cmp);
    printf("%.3f\n", times[repeats / 2]);
    free(times);
    return sink == 12345.0;
}
