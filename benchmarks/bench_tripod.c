/*
 * bench_tripod.c -- ns per lockstep tick in C: the tripod (plant and three laws) against the
 * single leg (plant and one law), the same Case A short drop, side by side in one process.
 * Built and run by benchmarks/bench_tripod.py; prints "single tripod fused" medians (ns per tick):
 * the tripod with its fast engine (the default) and with the fused one (LRT_ENGINE_FUSED).
 *   bench_tripod TICKS RUNS REPEATS
 * A tick: the contact force at the tick's state, the law on it for every leg, one plant
 * advance of 1 ms (2 RK4 substeps). A run: the first TICKS ticks of the drop from release
 * (24 ms in the air, then in contact: the touchdown located inside its substep; the rebound
 * leaves the ground at about 0.5 s and flies until about 17.7 s). A repeat: RUNS runs.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>

#include "bench_timing.h"

#include "lrt_impedance.h"
#include "lrt_plant.h"
#include "lrt_tripod.h"

static const double Q0 = 0.7068583470577035;

static double single_leg(const lrt_controller *c, const lrt_plant_params *p, long ticks)
{
    lrt_plant_state s;
    const double q[2] = {Q0, Q0};
    long k;
    lrt_plant_init(&s, 0.8486, -0.4243, q);
    for (k = 0; k < ticks; ++k) {
        lrt_foot_force f;
        double pen;
        lrt_joint_state js = {{s.q[1], s.q[2]}, {s.dq[1], s.dq[2]}};
        lrt_impedance_output out;
        lrt_plant_contact_force(p, &s, &f, &pen);
        lrt_impedance_torque(c, &js, &f, &out);
        lrt_plant_advance(p, &s, out.tau);
    }
    return s.q[0];
}

static double tripod(const lrt_controller *c, const lrt_tripod_params *p, long ticks)
{
    lrt_tripod_state s;
    const double pos[3] = {0.0, 0.8486, 0.0}, att[4] = {1.0, 0.0, 0.0, 0.0};
    const double vel[3] = {0.0, -0.4243, 0.0}, rate[3] = {0.0, 0.0, 0.0};
    const double q[6] = {Q0, Q0, Q0, Q0, Q0, Q0};
    long k;
    lrt_tripod_init(&s, pos, att, vel, rate, q);
    for (k = 0; k < ticks; ++k) {
        lrt_tripod_foot feet[3];
        double tau[6];
        int i;
        lrt_tripod_feet(p, &s, feet);
        for (i = 0; i < 3; ++i) {
            lrt_joint_state js = {{s.q[2 * i], s.q[2 * i + 1]}, {s.dq[2 * i], s.dq[2 * i + 1]}};
            lrt_foot_force f = {feet[i].leg_frame_force[1], feet[i].leg_frame_force[0]};
            lrt_impedance_output out;
            lrt_impedance_torque(c, &js, &f, &out);
            tau[2 * i] = out.tau[0];
            tau[2 * i + 1] = out.tau[1];
        }
        lrt_tripod_advance(p, &s, tau);
    }
    return s.position[1];
}

int main(int argc, char **argv)
{
    const long ticks = argc > 1 ? atol(argv[1]) : 500;
    const int runs = argc > 2 ? atoi(argv[2]) : 20;
    const int repeats = argc > 3 ? atoi(argv[3]) : 7;
    const lrt_leg_params leg = {.body_mass = 30.0, .mass_1 = 10.0, .length_1 = 1.0, .inertia_1 = 10.0,
                                .mass_2 = 5.0, .length_2 = 0.5, .inertia_2 = 10.0, .gravity = 0.001};
    const lrt_controller c = {
        .leg = leg,
        .gains = {.m_fx = 10.0, .m_fy = 10.0, .b_fx = 1000.0, .b_fy = 1000.0, .k_fx = 8.0, .k_fy = 8.0},
        .q_ref = {Q0, Q0}, .torque_limit = {1e4, 1e4}, .joint_min = {-1.6, 0.0}, .joint_max = {1.6, 2.6},
        .singular_sin_min = 0.05, .force_convention = LRT_FORCE_COMPRESS_UNDER_LOAD};
    const lrt_plant_params sp = {.leg = leg, .contact_stiffness = 1e4, .contact_damping = 1e3,
                                 .friction_coefficient = 0.5, .friction_stiffness = 1e4, .friction_damping = 1e3,
                                 .contact_law = LRT_CONTACT_KELVIN_VOIGT, .tick_s = 1e-3, .substeps = 2};
    lrt_tripod_params tp = {.leg = leg, .body_mass = 90.0, .body_inertia = {7.5, 11.25, 7.5},
                            .segment_axial_inertia = {0.1, 0.1}, .segment_third_inertia = {10.0, 10.0},
                            .hip_radius = 0.5, .ground_normal = {0.0, 1.0, 0.0},
                            .contact_law = LRT_CONTACT_KELVIN_VOIGT, .tick_s = 1e-3, .substeps = 2};
    double *single_ns = malloc(sizeof(double) * (size_t)repeats);
    double *tripod_ns = malloc(sizeof(double) * (size_t)repeats);
    double *fused_ns = malloc(sizeof(double) * (size_t)repeats);
    lrt_tripod_params fused;
    double height = 0.0;
    int r, i, n;
    if (single_ns == NULL || tripod_ns == NULL || fused_ns == NULL || lrt_controller_check(&c) != LRT_CONFIG_OK) return 1;
    for (i = 0; i < 3; ++i) {
        const lrt_tripod_foot_ground g = {0.0, 1e4, 1e3, 0.5, 1e4, 1e3};
        tp.foot[i] = g;
    }
    fused = tp;
    fused.engine = LRT_ENGINE_FUSED;
    for (r = 0; r < repeats; ++r) {  /* alternating, so that a noisy moment hits both */
        double t0 = now_ns();
        for (n = 0; n < runs; ++n) height += single_leg(&c, &sp, ticks);
        single_ns[r] = (now_ns() - t0) / (double)(ticks * runs);
        t0 = now_ns();
        for (n = 0; n < runs; ++n) height += tripod(&c, &tp, ticks);
        tripod_ns[r] = (now_ns() - t0) / (double)(ticks * runs);
        t0 = now_ns();
        for (n = 0; n < runs; ++n) height += tripod(&c, &fused, ticks);
        fused_ns[r] = (now_ns() - t0) / (double)(ticks * runs);
    }
    qsort(single_ns, (size_t)repeats, sizeof(double), cmp);
    qsort(tripod_ns, (size_t)repeats, sizeof(double), cmp);
    qsort(fused_ns, (size_t)repeats, sizeof(double), cmp);
    printf("%.3f %.3f %.3f\n", single_ns[repeats / 2], tripod_ns[repeats / 2], fused_ns[repeats / 2]);
    free(single_ns);
    free(tripod_ns);
    free(fused_ns);
    return height == 12345.0;
}
