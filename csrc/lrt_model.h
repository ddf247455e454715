/*
 * lrt_model.h -- dynamics and foot kinematics of one lander leg.
 *
 * The single-leg model of Mitros, Garyfallidis & Papadopoulos, "On impedance
 * control for landing mechanisms on comets and planets" (Figure 1, Appendix):
 * a body of mass m_b moving along the inertial y axis only (x_b fixed), and a
 * two-segment leg hinged to it (hip q1, knee q2), segment CoMs at mid-length.
 *
 * Frames and signs
 *   - Inertial frame: y up, gravity along -y, x horizontal.
 *   - Generalized coordinates q = [y_b, q1, q2] (m, rad, rad).
 *   - q1 is measured from the downward vertical, q2 relative to segment 1;
 *     the foot is at (Eq. 11)
 *         x_f = x_b - l1 sin q1 - l2 sin(q1 + q2)
 *         y_f = y_b - l1 cos q1 - l2 cos(q1 + q2).
 *   - The external force on the foot is f_ex = [f_imp, f_f] (N): the normal
 *     ground reaction along +y first, friction along +x second (docs/model.md §3).
 *
 * Matrices are row-major flat arrays owned by the caller:
 *   3x3 -> double[9], 3x2 -> double[6], 2x2 -> double[4].
 *
 * Every function is pure: no globals, no allocation, no I/O.
 */
#ifndef LRT_MODEL_H
#define LRT_MODEL_H

#include <stdint.h>

/* Leg and body parameters, SI units (Section 5 of the paper). The fields are
 * the schema's keys of configs/lander.yaml, in the same order, by the rule of
 * lander_rt/cfields.py: body_mass = leg.body_mass_kg, <quantity>_1 and
 * <quantity>_2 = leg.hip_segment / leg.knee_segment.<quantity>_<unit>,
 * gravity = leg.gravity_mps2. */
typedef struct {
    double body_mass;    /* m_b, kg: the share of the lander seen by one leg */
    double mass_1;       /* m_1, kg: hip (upper) segment */
    double length_1;     /* l_1, m */
    double inertia_1;    /* I_1, kg m^2, about the segment CoM */
    double mass_2;       /* m_2, kg: knee (lower) segment */
    double length_2;     /* l_2, m */
    double inertia_2;    /* I_2, kg m^2, about the segment CoM */
    double gravity;      /* g, m/s^2, acting along -y */
} lrt_leg_params;

/* Joint state of the actuated coordinates q_ac = [q1, q2] (Eq. 3). */
typedef struct {
    double q[2];         /* rad: [hip q1, knee q2] */
    double dq[2];        /* rad/s */
} lrt_joint_state;

/* Measured external force on the foot, f_ex of Eq. (4). */
typedef struct {
    double f_imp;        /* N: the normal force, along +y (the ground pushing the foot up > 0) */
    double f_f;          /* N: friction, along +x */
} lrt_foot_force;

/* Generalized joint-space dynamics of Eqs. (5)-(6). */
typedef struct {
    double mass[4];          /* M_g, kg m^2, 2x2 */
    double jacobian_t[4];    /* J_g^T, m, 2x2: maps f_ex [N] to joint torque [N m] */
    double bias[2];          /* C_g, N m: gravity, Coriolis, centrifugal */
} lrt_generalized_dynamics;

/* Foot position relative to the body and its rate, Eqs. (10)-(12). */
typedef struct {
    double x_rel;        /* x~, m */
    double y_rel;        /* y~, m (> 0: the leg is shorter than at the reference) */
    double dx_rel;       /* dx~/dt, m/s */
    double dy_rel;       /* dy~/dt, m/s */
    double a[4];         /* a_ij, m/rad, 2x2 row-major: [x~'' y~'']^T = a q'' + n */
    double n[2];         /* n_i, m/s^2 */
} lrt_foot_kinematics;

/* The sines and cosines of a configuration's q1, q2 and q1 + q2 (rad). */
typedef struct {
    double s1;
    double c1;
    double s2;
    double c2;
    double s12;
    double c12;
} lrt_leg_trig;

/* The sines and cosines of q = [y_b, q1, q2], as every function here computes them. */
void lrt_leg_trig_eval(const double q[3], lrt_leg_trig *t);

/* Foot position in the inertial frame, Eq. (11). q = [y_b, q1, q2]. */
void lrt_foot_position(const lrt_leg_params *p, const double q[3], double x_b,
                       double foot_xy[2]);

/* The same at a configuration given by y_b and its sines and cosines t. */
void lrt_foot_position_at(const lrt_leg_params *p, const lrt_leg_trig *t, double y_b, double x_b,
                          double foot_xy[2]);

/* Mass matrix M(q) of Eq. (1), Appendix (with a_c2 read as l_c2). */
void lrt_mass_matrix(const lrt_leg_params *p, const double q[3], double m[9]);

/* Bias vector C(q, dq) of Eq. (1): gravity, centrifugal and Coriolis terms. */
void lrt_bias_vector(const lrt_leg_params *p, const double q[3],
                     const double dq[3], double c[3]);

/* Contact Jacobian transpose J^T(q) of Eq. (1): column 0 is d(y_f)/dq,
 * column 1 is d(x_f)/dq, so that J^T f_ex is the generalized force. */
void lrt_contact_jacobian_t(const lrt_leg_params *p, const double q[3],
                            double jt[6]);

/* M_g, J_g^T and C_g of Eq. (6), eliminating the unactuated y_b with f_b = 0.
 * They depend on the joint state only (y_b and its rate do not enter). */
void lrt_generalized_dynamics_eval(const lrt_leg_params *p,
                                   const lrt_joint_state *s,
                                   lrt_generalized_dynamics *out);

/* x~, y~ (Eq. 10) against the reference configuration q_ref = [q10, q20],
 * their rates, and a_ij, n_i of Eq. (12). */
void lrt_foot_kinematics_eval(const lrt_leg_params *p, const double q_ref[2],
                              const lrt_joint_state *s,
                              lrt_foot_kinematics *out);

/* M, C, J^T and the foot position at x_b = 0 of a configuration given by y_b and its sines and
 * cosines t (lrt_leg_trig_eval's, or an integrator's that carries them from stage to stage): the
 * same expressions as lrt_mass_matrix, lrt_bias_vector, lrt_contact_jacobian_t and
 * lrt_foot_position (the ground side's plant integrates with it). */
void lrt_model_terms_at(const lrt_leg_params *p, const lrt_leg_trig *t, double y_b, const double dq[3],
                        double m[9], double c[3], double jt[6], double foot_xy[2]);

/* Both of the above and sin q2 from one set of sines and cosines, for the law's tick: the same
 * values as the separate calls. */
void lrt_law_terms_eval(const lrt_leg_params *p, const double q_ref[2], const lrt_joint_state *s,
                        lrt_foot_kinematics *fk, lrt_generalized_dynamics *gd, double *sin_q2);

/* The same from the state's sines and cosines t (lrt_leg_trig_eval's of s->q): a target's libm can
 * be told apart from its arithmetic by feeding one machine's t to the other. */
void lrt_law_terms_at(const lrt_leg_params *p, const double q_ref[2], const lrt_leg_trig *t,
                      const lrt_joint_state *s, lrt_foot_kinematics *fk, lrt_generalized_dynamics *gd,
                      double *sin_q2);

#endif /* LRT_MODEL_H */
