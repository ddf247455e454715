/*
 * lrt_tripod.h -- the "true" tripod lander and its ground (ground side).
 *
 * A rigid body (the lumped lander, mass m_l) and three identical two-segment
 * legs, twelve degrees of freedom: the body's position and attitude, and the
 * hip and knee of each leg. docs/tripod.md derives the equations.
 *
 * Frames and signs
 *   - World: y up, gravity along -y (as the single leg); x, z horizontal.
 *   - Body: its CoM at `position`; its axis y (up when level). Hips at
 *     azimuths 0, 120 and 240 degrees, counter-clockwise seen from above (a
 *     positive rotation about +y), leg 0 on the body's +x, on a circle of
 *     radius hip_radius at the height of the CoM.
 *   - Leg frame i (fixed to the body): y along the body axis, x radially
 *     inward, z = x cross y. The leg moves in its x-y plane; q1 from the
 *     downward body axis, q2 relative to segment 1; q1, q2 > 0 place the foot
 *     outward: in leg-frame coordinates, from the hip,
 *         x = -l1 sin q1 - l2 sin(q1 + q2),  y = -l1 cos q1 - l2 cos(q1 + q2),
 *     Eq. (11) of the single leg unchanged. The joint axis is -z.
 *   - The foot force resolved in the leg frame: +y the controller's normal
 *     input f_imp, +x its friction input f_f, z the out-of-plane part.
 *   - Velocities: the body's CoM velocity and angular velocity are held in
 *     body-frame components (then the mass matrix depends on the joint angles
 *     only); the attitude is a unit quaternion [w, x, y, z], body to world,
 *     renormalised after every substep.
 *
 * Ground: a plane through the world origin with a configured unit normal
 * (a slope), each foot with its own height offset along the normal (a rock
 * > 0, a hole < 0) and its own contact parameters. Contact per foot: the
 * single leg's Kelvin-Voigt normal law (literal or clipped) and a
 * two-dimensional tangential spring-damper anchored at touchdown, bounded by
 * the friction cone mu |f_n| (slipping drags the anchor). Each foot's mode is
 * fixed for a whole RK4 step; touchdown and liftoff are located inside the
 * step as lrt_plant does, foot by foot.
 *
 * The body meets the ground too: LRT_TRIPOD_BODY_POINTS points on its cylinder's rims (bottom
 * and top), each with the normal law clipped at zero (it never pulls) and a viscous tangential
 * force bounded by mu f_n (no anchor: the body does not stick), continuous in the state (no
 * event is located for them). A body that strikes the ground is logged and judged.
 *
 * Joints: each hip and knee has mechanical stops at joint_min / joint_max; beyond one a
 * one-sided spring-damper (stop_stiffness, stop_damping) adds its torque to the command, pushing
 * the joint back, never pulling it in (a limp leg folds onto its stops, not through them).
 *
 * Pure functions of caller-owned structs: no globals, no allocation, no I/O.
 */
#ifndef LRT_TRIPOD_H
#define LRT_TRIPOD_H

#include <stdint.h>

#include "lrt_model.h"
#include "lrt_plant.h"   /* LRT_CONTACT_*, LRT_PLANT_MAX_*, LRT_EVENT_TOLERANCE_M */

/* The body's contact points: this many on each rim of its cylinder. */
#define LRT_TRIPOD_BODY_RIM_POINTS 8
#define LRT_TRIPOD_BODY_POINTS (2 * LRT_TRIPOD_BODY_RIM_POINTS)

/* Beyond this |angular rate| of the body (rad/s) the integration has diverged. */
#define LRT_TRIPOD_MAX_RATE_RADPS 1e4

/* The ground under one foot. */
typedef struct {
    double height_offset;            /* m, along the normal: > 0 a rock (a plateau), < 0 a hole */
    double contact_stiffness;        /* k_i, N/m */
    double contact_damping;          /* b_i, N s/m */
    double friction_coefficient;     /* mu */
    double friction_stiffness;       /* k_fr, N/m */
    double friction_damping;         /* b_fr, N s/m */
} lrt_tripod_foot_ground;

typedef struct {
    lrt_leg_params leg;              /* each leg's segments and gravity (leg.body_mass unused) */
    double body_mass;                /* m_l, kg: the whole body */
    double body_inertia[3];          /* principal, about the body's x, y (axis), z through its CoM, kg m^2 */
    double segment_axial_inertia[2]; /* about each segment's long axis, kg m^2 */
    double segment_third_inertia[2]; /* about each segment's axis normal to the long axis and the joint axis */
    double hip_radius;               /* r_h, m */
    double ground_normal[3];         /* world, unit length (the caller normalises): the plane's upward normal */
    lrt_tripod_foot_ground foot[3];  /* per foot: leg 0, 1, 2 */
    int32_t contact_law;             /* LRT_CONTACT_* of lrt_plant.h */
    double joint_min[2];             /* rad: each leg's mechanical stops, hip and knee ... */
    double joint_max[2];
    double stop_stiffness;           /* N m/rad: ... a joint beyond one is pushed back by this spring ... */
    double stop_damping;             /* N m s/rad: ... and damper, never pulled (0 and 0: no stops) */
    double body_radius;              /* m: the body's shape for its contact with the ground, a cylinder ... */
    double body_height;              /* m: ... about its axis through the CoM (0: the body never touches) */
    lrt_tripod_foot_ground body_ground; /* the ground the body meets (height_offset unused: the plane's) */
    double tick_s;                   /* control period, s (torques held over it) */
    int32_t substeps;                /* RK4 steps per tick */
    int32_t engine;                  /* LRT_ENGINE_* of lrt_plant.h (docs/tripod.md, "Two engines") */
} lrt_tripod_params;

/* A foot's friction anchor: a world point, kept as where the body and the foot were when it was
 * set (at touchdown, or where the last slip dragged it) plus a tangential offset, so that the
 * spring's stretch is formed from differences of nearby quantities (the foot's motion in its leg's
 * plane, the body's since then), not of coordinates metres from the origin:
 *   anchor = body_position + attitude * (the foot's point in its leg's plane) + offset. */
typedef struct {
    double body_position[3];         /* m, world */
    double attitude[9];              /* body-to-world rotation then, row-major */
    double foot[2];                  /* m: the foot then, in its leg's plane (leg-frame x, y) */
    double offset[3];                /* m, world */
} lrt_tripod_anchor;

/* The sines and cosines of one leg's hip angle q1 and of q1 + q2 (its knee segment's angle). */
typedef struct {
    double s1, c1, s12, c12;
} lrt_tripod_leg_trig;

typedef struct {
    double position[3];              /* body CoM, world, m */
    double attitude[4];              /* unit quaternion [w, x, y, z], body to world */
    double velocity[3];              /* body CoM velocity, body-frame components, m/s */
    double rate[3];                  /* body angular velocity, body-frame components, rad/s */
    double q[6];                     /* [hip 0, knee 0, hip 1, knee 1, hip 2, knee 2], rad */
    double dq[6];                    /* rad/s */
    int32_t in_contact[3];           /* each foot in the ground at the last substep boundary */
    lrt_tripod_anchor anchor[3];     /* rest of each foot's friction spring while in contact */
    lrt_tripod_leg_trig trig[3];     /* each leg's sines and cosines, set by lrt_tripod_init and carried
                                        by each advance of the fast engine (turned step by step, computed
                                        anew from libm every LRT_PLANT_TRIG_RESYNC_TICKS advances); the
                                        fused engine reads libm's at every evaluation and leaves these
                                        libm's of q after each advance */
    int32_t trig_age;                /* advances since trig was computed from libm */
} lrt_tripod_state;

/* What one foot feels and where it is, at a state (its contact mode as the state holds it). */
typedef struct {
    double position[3];              /* world, m */
    double velocity[3];              /* world, m/s */
    double penetration;              /* m along the normal, > 0 in the ground */
    double force[3];                 /* the ground's force on the foot, world, N */
    double leg_frame_force[3];       /* the same in leg-frame components: [f_f (+x), f_imp (+y), out of plane (+z)] */
    double anchor[3];                /* world, m: the friction spring's rest point (while in contact) */
    int32_t in_contact;
    int32_t slipping;                /* the tangential force is at the cone */
} lrt_tripod_foot;

/* The ground's force on the body at a state (world, N; its normal part's sum in normal_force) and
 * the lowest body point's height above the plane along its normal (m, < 0: in the ground; while
 * no point can reach the plane, a lower bound: the CoM's height less the body's reach). */
void lrt_tripod_body_contact(const lrt_tripod_params *p, const lrt_tripod_state *s, double force[3],
                             double *normal_force, double *lowest);

/* Each foot at a state. */
void lrt_tripod_feet(const lrt_tripod_params *p, const lrt_tripod_state *s, lrt_tripod_foot feet[3]);

/* Advance one tick of p->tick_s with the six joint torques tau [N m] held. */
void lrt_tripod_advance(const lrt_tripod_params *p, lrt_tripod_state *s, const double tau[6]);

/* Kinetic and gravitational potential energy (J; V = 0 with every mass at y = 0), and the
 * contact springs' 1/2 k pen^2 of the feet in contact. */
void lrt_tripod_energy(const lrt_tripod_params *p, const lrt_tripod_state *s, double *kinetic,
                       double *potential, double *contact_springs);

/* The whole system's CoM position (m) and velocity (m/s), world. */
void lrt_tripod_com(const lrt_tripod_params *p, const lrt_tripod_state *s, double position[3],
                    double velocity[3]);

/* World positions of every hip, knee and foot ([leg][point][xyz]: hip, knee, foot). */
void lrt_tripod_points(const lrt_tripod_params *p, const lrt_tripod_state *s, double points[3][3][3]);

/* The generalized accelerations at a state in its contact modes: body-frame CoM acceleration
 * components dv/dt (m/s^2), angular acceleration (rad/s^2), joints (rad/s^2); for tests. */
void lrt_tripod_accelerations(const lrt_tripod_params *p, const lrt_tripod_state *s, const double tau[6],
                              double dv[3], double domega[3], double ddq[6]);

/* 1 if every coordinate is finite, the attitude a unit quaternion (to 1e-6), the body's height,
 * speed and joint rates inside lrt_plant's bounds and its rate inside LRT_TRIPOD_MAX_RATE_RADPS,
 * else 0. */
int32_t lrt_tripod_state_valid(const lrt_tripod_state *s);

/* A state at rest in its joints, in the air: body at position with attitude (normalised here; a
 * zero quaternion gives a state that lrt_tripod_state_valid() refuses),
 * world velocity (m/s) and body-frame angular velocity (rad/s), joints at q. */
void lrt_tripod_init(lrt_tripod_state *s, const double position[3], const double attitude[4],
                     const double world_velocity[3], const double rate[3],
                     const double q[6]);

#endif /* LRT_TRIPOD_H */
