/*
 * lrt_model.c -- the Appendix's M, C, J^T; Eq. (6); Eqs. (10)-(12).
 *
 * Appendix typos read as in docs/model.md §2: a_c2 is l_c2, q11/q12 are q1/q2.
 * l_ci = l_i / 2 (segment CoMs at mid-length).
 */
#include "lrt_model.h"

#include <math.h>

/* sin and cos of q1, q2 and q1 + q2: every function below takes its sines and cosines from here,
 * so that one evaluation and several give the same doubles. */
static lrt_leg_trig trig_of(double q1, double q2)
{
    lrt_leg_trig t;
    const double q12 = q1 + q2;
    t.s1 = sin(q1);
    t.c1 = cos(q1);
    t.s2 = sin(q2);
    t.c2 = cos(q2);
    t.s12 = sin(q12);
    t.c12 = cos(q12);
    return t;
}

static void foot_position(const lrt_leg_params *p, const lrt_leg_trig *t, double y_b, double x_b, double foot_xy[2])
{
    /* Eq. (11) */
    foot_xy[0] = x_b - p->length_1 * t->s1 - p->length_2 * t->s12;
    foot_xy[1] = y_b - p->length_1 * t->c1 - p->length_2 * t->c12;
}

void lrt_leg_trig_eval(const double q[3], lrt_leg_trig *t)
{
    *t = trig_of(q[1], q[2]);
}

void lrt_foot_position_at(const lrt_leg_params *p, const lrt_leg_trig *t, double y_b, double x_b,
                          double foot_xy[2])
{
    foot_position(p, t, y_b, x_b, foot_xy);
}

void lrt_foot_position(const lrt_leg_params *p, const double q[3], double x_b,
                       double foot_xy[2])
{
    const lrt_leg_trig t = trig_of(q[1], q[2]);
    foot_position(p, &t, q[0], x_b, foot_xy);
}

static void mass_matrix(const lrt_leg_params *p, const lrt_leg_trig *t, double m[9])
{
    const double lc1 = 0.5 * p->length_1;
    const double lc2 = 0.5 * p->length_2;
    const double m1 = p->mass_1;
    const double m2 = p->mass_2;
    const double s1 = t->s1;
    const double s12 = t->s12;
    const double c2 = t->c2;

    const double m_12 = (lc1 * m1 + p->length_1 * m2) * s1 + lc2 * m2 * s12;
    const double m_13 = lc2 * m2 * s12;
    const double m_22 = p->inertia_1 + p->inertia_2 + lc1 * lc1 * m1
                        + (p->length_1 * p->length_1 + lc2 * lc2) * m2
                        + 2.0 * p->length_1 * lc2 * m2 * c2;
    const double m_23 = p->inertia_2 + lc2 * lc2 * m2 + p->length_1 * lc2 * m2 * c2;
    const double m_33 = p->inertia_2 + lc2 * lc2 * m2;

    m[0] = m1 + m2 + p->body_mass; m[1] = m_12; m[2] = m_13;
    m[3] = m_12;                   m[4] = m_22; m[5] = m_23;
    m[6] = m_13;                   m[7] = m_23; m[8] = m_33;
}

static void bias_vector(const lrt_leg_params *p, const lrt_leg_trig *t, const double dq[3], double c[3])
{
    const double lc1 = 0.5 * p->length_1;
    const double lc2 = 0.5 * p->length_2;
    const double m1 = p->mass_1;
    const double m2 = p->mass_2;
    const double g = p->gravity;
    const double w1 = dq[1];
    const double w12 = dq[1] + dq[2];
    const double s1 = t->s1;
    const double c1 = t->c1;
    const double s2 = t->s2;
    const double s12 = t->s12;
    const double c12 = t->c12;
    const double first_moment_1 = lc1 * m1 + p->length_1 * m2;

    /* C_11: cos q1 cos q2 - sin q1 sin q2 of the Appendix is cos(q1 + q2). */
    c[0] = g * (m1 + m2 + p->body_mass) + first_moment_1 * c1 * w1 * w1
           + lc2 * m2 * c12 * w12 * w12;
    c[1] = g * first_moment_1 * s1 + lc2 * g * m2 * s12
           - p->length_1 * lc2 * m2 * s2 * dq[2] * (2.0 * dq[1] + dq[2]);
    c[2] = lc2 * m2 * (g * s12 + p->length_1 * s2 * w1 * w1);
}

static void contact_jacobian_t(const lrt_leg_params *p, const lrt_leg_trig *t, double jt[6])
{
    const double l2s12 = p->length_2 * t->s12;
    const double l2c12 = p->length_2 * t->c12;
    /* Rows: y_b, q1, q2. Columns: f_imp (along y), f_f (along x). */
    jt[0] = 1.0;                                 jt[1] = 0.0;
    jt[2] = l2s12 + p->length_1 * t->s1;         jt[3] = -(l2c12 + p->length_1 * t->c1);
    jt[4] = l2s12;                               jt[5] = -l2c12;
}

void lrt_mass_matrix(const lrt_leg_params *p, const double q[3], double m[9])
{
    const lrt_leg_trig t = trig_of(q[1], q[2]);
    mass_matrix(p, &t, m);
}

void lrt_bias_vector(const lrt_leg_params *p, const double q[3],
                     const double dq[3], double c[3])
{
    const lrt_leg_trig t = trig_of(q[1], q[2]);
    bias_vector(p, &t, dq, c);
}

void lrt_contact_jacobian_t(const lrt_leg_params *p, const double q[3],
                            double jt[6])
{
    const lrt_leg_trig t = trig_of(q[1], q[2]);
    contact_jacobian_t(p, &t, jt);
}

void lrt_model_terms_at(const lrt_leg_params *p, const lrt_leg_trig *t, double y_b, const double dq[3],
                        double m[9], double c[3], double jt[6], double foot_xy[2])
{
    mass_matrix(p, t, m);
    bias_vector(p, t, dq, c);
    contact_jacobian_t(p, t, jt);
    foot_position(p, t, y_b, 0.0, foot_xy);
}

static void generalized_dynamics(const lrt_leg_params *p, const lrt_leg_trig *t, const lrt_joint_state *s,
                                 lrt_generalized_dynamics *out)
{
    const double dq[3] = {0.0, s->dq[0], s->dq[1]};
    double m[9];
    double c[3];
    double jt[6];
    double r[2];
    int i;
    int j;

    mass_matrix(p, t, m);
    bias_vector(p, t, dq, c);
    contact_jacobian_t(p, t, jt);

    /* Eq. (6): r = M~21 / M~11, a column divided by a scalar (docs/model.md §4). */
    r[0] = m[3] / m[0];
    r[1] = m[6] / m[0];
    for (i = 0; i < 2; ++i) {
        for (j = 0; j < 2; ++j) {
            out->mass[2 * i + j] = m[3 * (i + 1) + (j + 1)] - r[i] * m[j + 1];
            out->jacobian_t[2 * i + j] = jt[2 * (i + 1) + j] - r[i] * jt[j];
        }
        out->bias[i] = c[i + 1] - r[i] * c[0];
    }
}

void lrt_generalized_dynamics_eval(const lrt_leg_params *p,
                                   const lrt_joint_state *s,
                                   lrt_generalized_dynamics *out)
{
    const lrt_leg_trig t = trig_of(s->q[0], s->q[1]);
    generalized_dynamics(p, &t, s, out);
}

static void foot_kinematics(const lrt_leg_params *p, const double q_ref[2], const lrt_leg_trig *t,
                            const lrt_joint_state *s, lrt_foot_kinematics *out)
{
    const double l1 = p->length_1;
    const double l2 = p->length_2;
    const double w1 = s->dq[0];
    const double w12 = s->dq[0] + s->dq[1];
    const double s1 = t->s1;
    const double c1 = t->c1;
    const double s12 = t->s12;
    const double c12 = t->c12;
    const double r12 = q_ref[0] + q_ref[1];
    /* Body-to-foot offsets (x_b - x_f, y_b - y_f) from Eq. (11). */
    const double dx_ref = l1 * sin(q_ref[0]) + l2 * sin(r12);
    const double dy_ref = l1 * cos(q_ref[0]) + l2 * cos(r12);
    const double dx = l1 * s1 + l2 * s12;
    const double dy = l1 * c1 + l2 * c12;

    /* Eq. (10) */
    out->x_rel = dx_ref - dx;
    out->y_rel = dy_ref - dy;

    /* Eq. (12): a = d(x~, y~)/dq, n = (da/dt) dq. */
    out->a[0] = -(l1 * c1 + l2 * c12);
    out->a[1] = -l2 * c12;
    out->a[2] = l1 * s1 + l2 * s12;
    out->a[3] = l2 * s12;
    out->n[0] = l1 * s1 * w1 * w1 + l2 * s12 * w12 * w12;
    out->n[1] = l1 * c1 * w1 * w1 + l2 * c12 * w12 * w12;

    out->dx_rel = out->a[0] * s->dq[0] + out->a[1] * s->dq[1];
    out->dy_rel = out->a[2] * s->dq[0] + out->a[3] * s->dq[1];
}

void lrt_foot_kinematics_eval(const lrt_leg_params *p, const double q_ref[2],
                              const lrt_joint_state *s,
                              lrt_foot_kinematics *out)
{
    const lrt_leg_trig t = trig_of(s->q[0], s->q[1]);
    foot_kinematics(p, q_ref, &t, s, out);
}

void lrt_law_terms_eval(const lrt_leg_params *p, const double q_ref[2], const lrt_joint_state *s,
                        lrt_foot_kinematics *fk, lrt_generalized_dynamics *gd, double *sin_q2)
{
    const lrt_leg_trig t = trig_of(s->q[0], s->q[1]);
    lrt_law_terms_at(p, q_ref, &t, s, fk, gd, sin_q2);
}

void lrt_law_terms_at(const lrt_leg_params *p, const double q_ref[2], const lrt_leg_trig *t,
                      const lrt_joint_state *s, lrt_foot_kinematics *fk, lrt_generalized_dynamics *gd,
                      double *sin_q2)
{
    foot_kinematics(p, q_ref, t, s, fk);
    generalized_dynamics(p, t, s, gd);
    *sin_q2 = t->s2;
}
