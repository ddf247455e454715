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

/* The integrators of Eq. (1): the same model and RK4 steps, two evaluations of them. */
enum {
    /* Each stage's sines and cosines from the step start's turned by the stage's angle increment,
     * the solve by eliminating y_b (one division): within rounding of the fused engine, not its bits. */
    LRT_ENGINE_FAST = 0,
    /* Each stage's sines and cosines from libm, the solve by Cholesky: bit for bit the engine of
     * the releases before the fast one (tests and benchmarks compare against it). */
    LRT_ENGINE_FUSED = 1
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
    int32_t engine;                  /* LRT_ENGINE_* (docs/benchmarks.md, "The batch engine") */
} lrt_plant_params;

typedef struct {
    double q[3];                     /* [y_b (m), q1 (rad), q2 (rad)]; x_b = 0 */
    double dq[3];                    /* m/s, rad/s, rad/s */
    int32_t in_contact;              /* the foot was in the ground at the last substep boundary */
    double anchor_x;                 /* m: rest point of the friction spring while in contact */
    lrt_leg_trig trig;               /* the sines and cosines of q, set by lrt_plant_init and carried by
                                        each advance (the fused engine: libm's of q, the same doubles as
                                        computed anew; the fast engine: turned step by step, computed
                                        anew from libm every LRT_PLANT_TRIG_RESYNC_TICKS advances) */
    int32_t trig_age;                /* advances since trig was computed from libm (the fused engine: 0) */
} lrt_plant_state;

/* How often the fast engine's carried sines and cosines are computed anew from libm (advances):
 * each step's turn adds about an ulp of drift; this bounds it. */
#define LRT_PLANT_TRIG_RESYNC_TICKS 100

/* Contact force on the foot at a state, f_ex = [f_imp, f_f] (N), and the foot's
 * penetration (m, > 0 in the ground), from the state's carried sines and cosines. In contact the
 * friction spring pulls toward the state's anchor; out of contact the force is zero. */
void lrt_plant_contact_force(const lrt_plant_params *p, const lrt_plant_state *s,
                             lrt_foot_force *f, double *penetration);

/* At a state, from its carried sines and cosines: the contact force (as lrt_plant_contact_force),
 * the foot position [x_f, y_f] (m) and the CoM's vertical velocity (m/s, as lrt_plant_com_velocity):
 * a tick's sensor truth and log row. */
void lrt_plant_tick_kinematics(const lrt_plant_params *p, const lrt_plant_state *s, lrt_foot_force *f,
                               double foot[2], double *com_velocity);

/* Advance one tick of p->tick_s with the joint torques tau [N m] held. */
void lrt_plant_advance(const lrt_plant_params *p, lrt_plant_state *s, const double tau[2]);

/* Total mechanical energy T + V (J), V = 0 at y = 0, without the contact springs. */
double lrt_plant_energy(const lrt_plant_params *p, const lrt_plant_state *s);

/* Vertical velocity of the whole system's centre of mass (m/s), from the state's carried sines and cosines. */
double lrt_plant_com_velocity(const lrt_plant_params *p, const lrt_plant_state *s);

/* Physical bounds of a state: beyond them (or non-finite) the integration has diverged. */
#define LRT_PLANT_MAX_HEIGHT_M 1e7        /* |y_b| */
#define LRT_PLANT_MAX_SPEED_MPS 1e4       /* |dy_b| */
#define LRT_PLANT_MAX_JOINT_RATE_RADPS 1e4 /* |dq1|, |dq2| */

/* |foot height| (m) at a located touchdown or liftoff: the single leg's and the tripod's. */
#define LRT_EVENT_TOLERANCE_M 1e-12

/* 1 if every coordinate and rate is finite and inside the bounds above, else 0. */
int32_t lrt_plant_state_valid(const lrt_plant_state *s);

/* Initialise a state at rest in the air: body at y_b with velocity dy_b, joints at q. A state's q
 * is set only here (its trig follows q). */
void lrt_plant_init(lrt_plant_state *s, double y_b, double dy_b, const double q_joint[2]);

#endif /* LRT_PLANT_H */
