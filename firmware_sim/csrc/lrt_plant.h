/*
 * lrt_plant.h -- the "true" single-leg lander and its ground (ground side).
 *
 * Eq. (1), M q'' + C = tau + J^T f_ex with q = [y_b, q1, q2] and f_b = 0,
 * integrated with RK4 substeps inside each control tick (torque held), and the
 * ground contact: normal force per Eq. (7), friction per Eq. (8) as a
 * tangential spring-damper anchored where the foot touched down, bounded by
 * the friction cone, its anchor dragged along while it slips.
 *
 * Never part of the flight build: it reuses the core's model functions
 * (lrt_model.h) for M, C, J^T and the foot position.
 */
#ifndef LRT_PLANT_H
#define LRT_PLANT_H

#include <stdint.h>

#include "lrt_model.h"

/* Normal contact laws (docs/model.md §7). */
enum {
    /* Eq. (7) as written: f = k_i y_g + b_i dy_g while the foot penetrates;
     * it may pull (f < 0) as the foot rises out of the ground. */
    LRT_CONTACT_KELVIN_VOIGT = 0,
    /* Non-adhesive: the same force clipped at zero, never pulling. */
    LRT_CONTACT_KELVIN_VOIGT_CLIPPED = 1
};

typedef struct {
    lrt_leg_params leg;              /* the true lander (may differ from the controller's model) */
    double contact_stiffness;        /* k_i, N/m */
    double contact_damping;          /* b_i, N s/m */
    double friction_coefficient;     /* mu of Eq. (8) */
    double friction_stiffness;       /* k_fr, N/m */
    double friction_damping;         /* b_fr, N s/m */
    int32_t contact_law;             /* LRT_CONTACT_* */
    double tick_s;                   /* control period, s (torque held over it) */
    int32_t substeps;                /* RK4 steps per tick */
    int32_t reference_engine;        /* 1: each RK4 stage through the core's model functions, one call
                                        each (the engine before the fused evaluation: tests and
                                        benchmarks compare); 0: the same expressions from one set of
                                        sines and cosines per stage */
} lrt_plant_params;

typedef struct {
    double q[3];                     /* [y_b (m), q1 (rad), q2 (rad)]; x_b = 0 */
    double dq[3];                    /* m/s, rad/s, rad/s */
    int32_t in_contact;              /* the foot was in the ground at the last substep boundary */
    double anchor_x;                 /* m: rest point of the friction spring while in contact */
} lrt_plant_state;

/* Contact force on the foot at a state, f_ex = [f_imp, f_f] (N), and the foot's
 * penetration (m, > 0 in the ground). The friction spring uses the state's
 * anchor when in_contact, else it starts from zero length. */
void lrt_plant_contact_force(const lrt_plant_params *p, const lrt_plant_state *s,
                             lrt_foot_force *f, double *penetration);

/* The contact force of a state in contact, given its J^T and foot position (as
 * lrt_contact_jacobian_t and lrt_foot_position give them): for a caller that has them. */
void lrt_plant_contact_force_at(const lrt_plant_params *p, const lrt_plant_state *s, const double jt[6],
                                const double foot[2], lrt_foot_force *f);

/* Advance one tick of p->tick_s with the joint torques tau [N m] held. */
void lrt_plant_advance(const lrt_plant_params *p, lrt_plant_state *s, const double tau[2]);

/* Total mechanical energy T + V (J), V = 0 at y = 0, without the contact springs. */
double lrt_plant_energy(const lrt_plant_params *p, const lrt_plant_state *s);

/* Vertical velocity of the whole system's centre of mass (m/s). */
double lrt_plant_com_velocity(const lrt_plant_params *p, const lrt_plant_state *s);

/* Physical bounds of a state: beyond them (or non-finite) the integration has diverged. */
#define LRT_PLANT_MAX_HEIGHT_M 1e7        /* |y_b| */
#define LRT_PLANT_MAX_SPEED_MPS 1e4       /* |dy_b| */
#define LRT_PLANT_MAX_JOINT_RATE_RADPS 1e4 /* |dq1|, |dq2| */

/* |foot height| (m) at a located touchdown or liftoff: the single leg's and the tripod's. */
#define LRT_EVENT_TOLERANCE_M 1e-12

/* 1 if every coordinate and rate is finite and inside the bounds above, else 0. */
int32_t lrt_plant_state_valid(const lrt_plant_state *s);

/* Initialise a state at rest in the air: body at y_b with velocity dy_b, joints at q. */
void lrt_plant_init(lrt_plant_state *s, double y_b, double dy_b, const double q_joint[2]);

#endif /* LRT_PLANT_H */
