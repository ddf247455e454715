/*
 * lrt_plant.c -- Eq. (1) with ground contact, RK4 substeps inside a tick.
 */
#include "lrt_plant.h"
#include "lrt_turn.h"

#include <math.h>
#include <stddef.h>

/* Foot velocity [dy_f, dx_f] = J^T' dq (columns of J^T: y, x). */
static void foot_velocity(const double jt[6], const double dq[3], double v[2])
{
    v[0] = jt[0] * dq[0] + jt[2] * dq[1] + jt[4] * dq[2];
    v[1] = jt[1] * dq[0] + jt[3] * dq[1] + jt[5] * dq[2];
}

/* Eq. (7): the normal force f_imp (N) at penetration pen (m) and foot velocity dy_f (m/s). */
static double normal_force(const lrt_plant_params *p, double pen, double dy_f)
{
    double f_imp = p->contact_stiffness * pen - p->contact_damping * dy_f;
    if (p->contact_law == LRT_CONTACT_KELVIN_VOIGT_CLIPPED && f_imp < 0.0) {
        f_imp = 0.0;
    }
    return f_imp;
}

/* Eq. (8): the tangential spring-damper force, clamped to the cone mu |f_imp|.
 * While the literal Kelvin-Voigt law pulls (f_imp < 0) the bound is mu |f_imp|:
 * the adhesive contact holds tangentially as it holds normally. */
static double friction_force(const lrt_plant_params *p, double stretch, double dx_f, double f_imp,
                             int *slipping)
{
    const double bound = p->friction_coefficient * fabs(f_imp);
    double f_f = -p->friction_stiffness * stretch - p->friction_damping * dx_f;
    *slipping = 0;
    if (f_f > bound) {
        f_f = bound;
        *slipping = 1;
    } else if (f_f < -bound) {
        f_f = -bound;
        *slipping = 1;
    }
    return f_f;
}

/* The contact force in a given mode. In contact the laws of Eqs. (7)-(8) apply
 * smoothly even where an integrator stage has the foot slightly above the
 * ground: the mode changes only at located events (lrt_plant_advance), which
 * keeps the right-hand side of every RK4 step smooth. */
static void contact_at(const lrt_plant_params *p, const double dq[3], double anchor_x, const double jt[6],
                       const double foot[2], lrt_foot_force *f)
{
    double v[2];
    int slipping;
    foot_velocity(jt, dq, v);
    f->f_imp = normal_force(p, -foot[1], v[0]);
    f->f_f = friction_force(p, foot[0] - anchor_x, v[1], f->f_imp, &slipping);
}

void lrt_plant_tick_kinematics(const lrt_plant_params *p, const lrt_plant_state *s, lrt_foot_force *f,
                               double foot[2], double *com_velocity)
{
    double m[9], c[3], jt[6];
    lrt_model_terms_at(&p->leg, &s->trig, s->q[0], s->dq, m, c, jt, foot);
    if (s->in_contact) {
        contact_at(p, s->dq, s->anchor_x, jt, foot, f);
    } else {
        f->f_imp = 0.0;
        f->f_f = 0.0;
    }
    *com_velocity = (m[0] * s->dq[0] + m[1] * s->dq[1] + m[2] * s->dq[2]) / m[0];
}

void lrt_plant_contact_force(const lrt_plant_params *p, const lrt_plant_state *s,
                             lrt_foot_force *f, double *penetration)
{
    double foot[2], com_velocity;
    lrt_plant_tick_kinematics(p, s, f, foot, &com_velocity);
    *penetration = -foot[1];
}

/* Solve M x = b for symmetric positive definite 3x3 M (Cholesky), l00 = sqrt(m[0]) given: m[0]
 * is the lander's total mass, the same at every stage. (The fused engine.) */
static void solve_spd3_l00(const double m[9], double l00, const double b[3], double x[3])
{
    const double l10 = m[3] / l00, l20 = m[6] / l00;
    const double l11 = sqrt(m[4] - l10 * l10);
    const double l21 = (m[7] - l20 * l10) / l11;
    const double l22 = sqrt(m[8] - l20 * l20 - l21 * l21);
    const double y0 = b[0] / l00;
    const double y1 = (b[1] - l10 * y0) / l11;
    const double y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    x[2] = y2 / l22;
    x[1] = (y1 - l21 * x[2]) / l11;
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00;
}

/* The same solve by eliminating y_b (the Schur complement of m[0], Eq. (6)'s M_g) and Cramer's rule
 * on the 2x2 that is left: one division, with inv_m0 = 1 / m[0] given. (The fast engine.) */
static void solve_spd3_schur(const double m[9], double inv_m0, const double b[3], double x[3])
{
    const double r1 = m[3] * inv_m0, r2 = m[6] * inv_m0;
    const double g11 = m[4] - r1 * m[3], g12 = m[5] - r1 * m[6], g22 = m[8] - r2 * m[6];
    const double y1 = b[1] - r1 * b[0], y2 = b[2] - r2 * b[0];
    const double inv_det = 1.0 / (g11 * g22 - g12 * g12);
    x[1] = (g22 * y1 - g12 * y2) * inv_det;
    x[2] = (g11 * y2 - g12 * y1) * inv_det;
    x[0] = (b[0] - m[3] * x[1] - m[6] * x[2]) * inv_m0;
}

/* The total mass m[0] of lrt_mass_matrix, computed as it computes it. */
static double total_mass(const lrt_leg_params *l)
{
    return l->mass_1 + l->mass_2 + l->body_mass;
}

/* q'' of Eq. (1) with f_b = 0 at the configuration y_b, t (its sines and cosines) and rates dq. */
static void acceleration(const lrt_plant_params *p, const lrt_leg_trig *t, double y_b, const double dq[3],
                         const double tau[2], int32_t in_contact, double anchor_x, double l00, double inv_m0,
                         double ddq[3])
{
    double m[9], c[3], jt[6], foot[2], rhs[3];
    lrt_foot_force f;
    int i;
    lrt_model_terms_at(&p->leg, t, y_b, dq, m, c, jt, foot);
    if (in_contact) {
        contact_at(p, dq, anchor_x, jt, foot, &f);
    } else {
        f.f_imp = 0.0;
        f.f_f = 0.0;
    }
    for (i = 0; i < 3; ++i) {
        rhs[i] = (i == 0 ? 0.0 : tau[i - 1]) + jt[2 * i] * f.f_imp + jt[2 * i + 1] * f.f_f - c[i];
    }
    if (p->engine == LRT_ENGINE_FUSED) {
        solve_spd3_l00(m, l00, rhs, ddq);
    } else {
        solve_spd3_schur(m, inv_m0, rhs, ddq);
    }
}

/* t0's angles q1, q2 turned by d1, d2 (rad): sin(a + d) = sin a cos d + cos a sin d, and q1 + q2's
 * from the sum formulas. */
static lrt_leg_trig turned(const lrt_leg_trig *t0, double d1, double d2)
{
    lrt_leg_trig t;
    double sd, cd;
    lrt_small_sincos(d1, &sd, &cd);
    t.s1 = t0->s1 * cd + t0->c1 * sd;
    t.c1 = t0->c1 * cd - t0->s1 * sd;
    lrt_small_sincos(d2, &sd, &cd);
    t.s2 = t0->s2 * cd + t0->c2 * sd;
    t.c2 = t0->c2 * cd - t0->s2 * sd;
    t.s12 = t.s1 * t.c2 + t.c1 * t.s2;
    t.c12 = t.c1 * t.c2 - t.s1 * t.s2;
    return t;
}

/* The sines and cosines of q = q0 + dq_step (rad), q0's being t0: libm's of q in the fused engine,
 * t0 turned by dq_step in the fast one. */
static lrt_leg_trig trig_after(const lrt_plant_params *p, const lrt_leg_trig *t0, const double q[3],
                               const double dq_step[3])
{
    lrt_leg_trig t;
    if (p->engine == LRT_ENGINE_FUSED) {
        lrt_leg_trig_eval(q, &t);
        return t;
    }
    return turned(t0, dq_step[1], dq_step[2]);
}

/* The stage of an RK4 step at q = s->q + a kq (kq NULL: s->q itself, t0 its sines and cosines), rates v. */
static void stage(const lrt_plant_params *p, const lrt_plant_state *s, const lrt_leg_trig *t0, double a,
                  const double kq[3], const double v[3], const double tau[2], double l00, double inv_m0,
                  double ddq[3])
{
    if (kq == NULL) {
        acceleration(p, t0, s->q[0], v, tau, s->in_contact, s->anchor_x, l00, inv_m0, ddq);
    } else {
        double q[3], d[3];
        lrt_leg_trig t;
        int i;
        for (i = 0; i < 3; ++i) {
            d[i] = a * kq[i];
            q[i] = s->q[i] + d[i];
        }
        t = trig_after(p, t0, q, d);
        acceleration(p, &t, q[0], v, tau, s->in_contact, s->anchor_x, l00, inv_m0, ddq);
    }
}

/* One RK4 step of length h from s (t0: the sines and cosines of s->q), in s's contact mode, into
 * q_out, dq_out and t_out (q_out's sines and cosines). */
static void rk4_step(const lrt_plant_params *p, const lrt_plant_state *s, const lrt_leg_trig *t0,
                     const double tau[2], double h, double l00, double inv_m0, double q_out[3], double dq_out[3],
                     lrt_leg_trig *t_out)
{
    double k1v[3], k2v[3], k3v[3], k4v[3], k2q[3], k3q[3], k4q[3], vt[3], step[3];
    const double half = 0.5 * h;
    int i;
    stage(p, s, t0, 0.0, NULL, s->dq, tau, l00, inv_m0, k1v);
    for (i = 0; i < 3; ++i) {
        vt[i] = s->dq[i] + half * k1v[i];
        k2q[i] = vt[i];
    }
    stage(p, s, t0, half, s->dq, vt, tau, l00, inv_m0, k2v);
    for (i = 0; i < 3; ++i) {
        vt[i] = s->dq[i] + half * k2v[i];
        k3q[i] = vt[i];
    }
    stage(p, s, t0, half, k2q, vt, tau, l00, inv_m0, k3v);
    for (i = 0; i < 3; ++i) {
        vt[i] = s->dq[i] + h * k3v[i];
        k4q[i] = vt[i];
    }
    stage(p, s, t0, h, k3q, vt, tau, l00, inv_m0, k4v);
    for (i = 0; i < 3; ++i) {
        step[i] = h / 6.0 * (s->dq[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
        q_out[i] = s->q[i] + step[i];
        dq_out[i] = s->dq[i] + h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
    *t_out = trig_after(p, t0, q_out, step);
}

static double foot_height(const lrt_plant_params *p, const lrt_leg_trig *t, double y_b)
{
    double foot[2];
    lrt_foot_position_at(&p->leg, t, y_b, 0.0, foot);
    return foot[1];
}

/* Does foot height y call for the other contact mode? */
static int leaves_mode(int32_t in_contact, double y)
{
    return in_contact ? y > 0.0 : y < 0.0;
}

/* Switch the contact mode at an event: touchdown sets the friction anchor. */
static void switch_mode(const lrt_plant_params *p, lrt_plant_state *s, const lrt_leg_trig *t)
{
    double foot[2];
    s->in_contact = !s->in_contact;
    if (s->in_contact) {
        lrt_foot_position_at(&p->leg, t, s->q[0], 0.0, foot);
        s->anchor_x = foot[0];
    }
}

/* While in contact and the friction force is at the cone, drag the anchor so that
 * the spring-damper gives exactly the bound (the foot slips). t: the sines and cosines of s->q. */
static void drag_anchor(const lrt_plant_params *p, lrt_plant_state *s, const lrt_leg_trig *t)
{
    double m[9], c[3], foot[2], jt[6], v[2];
    int slipping;
    if (!s->in_contact || p->friction_stiffness <= 0.0) return;
    lrt_model_terms_at(&p->leg, t, s->q[0], s->dq, m, c, jt, foot);
    foot_velocity(jt, s->dq, v);
    {
        const double f_imp = normal_force(p, -foot[1], v[0]);
        const double f_f = friction_force(p, foot[0] - s->anchor_x, v[1], f_imp, &slipping);
        if (slipping) s->anchor_x = foot[0] + (f_f + p->friction_damping * v[1]) / p->friction_stiffness;
    }
}

enum { MAX_EVENTS_PER_SUBSTEP = 4, EVENT_ITERATIONS = 20 };

/* A step of length h from s takes the foot from height y0 to y1 (m), across y_f = 0: locate
 * the crossing inside the step (Illinois regula falsi on the step fraction). Returns the
 * fraction theta in (0, 1] at which the step ends, its end state in q_out, dq_out, t_out. */
static double locate_event(const lrt_plant_params *p, const lrt_plant_state *s, const lrt_leg_trig *t0,
                           const double tau[2], double h, double l00, double inv_m0, double y0, double y1,
                           double q_out[3], double dq_out[3], lrt_leg_trig *t_out)
{
    double lo = 0.0, ylo = y0, hi = 1.0, yhi = y1, theta = 1.0;
    int it, side = 0;
    for (it = 0; it < EVENT_ITERATIONS; ++it) {
        double y;
        theta = lo + (hi - lo) * ylo / (ylo - yhi);
        rk4_step(p, s, t0, tau, theta * h, l00, inv_m0, q_out, dq_out, t_out);
        y = foot_height(p, t_out, q_out[0]);
        if (fabs(y) < LRT_EVENT_TOLERANCE_M) break;
        if (leaves_mode(s->in_contact, y)) {
            hi = theta;
            yhi = y;
            if (side == 1) ylo *= 0.5;
            side = 1;
        } else {
            lo = theta;
            ylo = y;
            if (side == -1) yhi *= 0.5;
            side = -1;
        }
    }
    return theta;
}

static void set_state(lrt_plant_state *s, const double q[3], const double dq[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        s->q[i] = q[i];
        s->dq[i] = dq[i];
    }
}

void lrt_plant_advance(const lrt_plant_params *p, lrt_plant_state *s, const double tau[2])
{
    const double h = p->tick_s / (double)p->substeps;
    const double m0 = total_mass(&p->leg);
    const double l00 = sqrt(m0), inv_m0 = 1.0 / m0;
    int32_t n;
    /* The sines and cosines of the state and its foot height, carried from each step's end to the
     * next step's start (the fused engine: libm's of the same q, the same doubles as computed anew). */
    lrt_leg_trig t;
    double y;
    if (p->engine != LRT_ENGINE_FUSED && s->trig_age >= LRT_PLANT_TRIG_RESYNC_TICKS) {
        lrt_leg_trig_eval(s->q, &s->trig);
        s->trig_age = 0;
    }
    t = s->trig;
    y = foot_height(p, &t, s->q[0]);
    for (n = 0; n < p->substeps; ++n) {
        double remaining = h;
        int events = 0;
        /* A state placed in the ground from outside (a reset) starts in contact. */
        if (leaves_mode(s->in_contact, y)) switch_mode(p, s, &t);
        while (remaining > 0.0) {
            double q1[3], dq1[3], y1;
            lrt_leg_trig t1;
            rk4_step(p, s, &t, tau, remaining, l00, inv_m0, q1, dq1, &t1);
            y1 = foot_height(p, &t1, q1[0]);
            if (events < MAX_EVENTS_PER_SUBSTEP && leaves_mode(s->in_contact, y1)) {
                /* Stop at the touchdown or liftoff, change mode, integrate the rest. */
                const double theta = locate_event(p, s, &t, tau, remaining, l00, inv_m0, y, y1, q1, dq1, &t1);
                set_state(s, q1, dq1);
                t = t1;
                remaining -= theta * remaining;
                switch_mode(p, s, &t);
                ++events;
                y = foot_height(p, &t, s->q[0]);
            } else {
                set_state(s, q1, dq1);
                t = t1;
                remaining = 0.0;
                y = y1;  /* the same function of the same q */
            }
        }
        drag_anchor(p, s, &t);  /* moves the anchor, not q: y holds */
    }
    s->trig = t;
    s->trig_age = p->engine == LRT_ENGINE_FUSED ? 0 : s->trig_age + 1;  /* the fused engine's is libm's */
}

double lrt_plant_energy(const lrt_plant_params *p, const lrt_plant_state *s)
{
    const lrt_leg_params *l = &p->leg;
    double m[9], kinetic = 0.0;
    int i, j;
    lrt_mass_matrix(l, s->q, m);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) kinetic += 0.5 * s->dq[i] * m[3 * i + j] * s->dq[j];
    }
    {
        const double c1y = s->q[0] - 0.5 * l->length_1 * cos(s->q[1]);
        const double c2y = s->q[0] - l->length_1 * cos(s->q[1]) - 0.5 * l->length_2 * cos(s->q[1] + s->q[2]);
        return kinetic + l->gravity * (l->body_mass * s->q[0] + l->mass_1 * c1y + l->mass_2 * c2y);
    }
}

double lrt_plant_com_velocity(const lrt_plant_params *p, const lrt_plant_state *s)
{
    /* The first row of M times dq is the system's vertical momentum. */
    lrt_foot_force f;
    double foot[2], com_velocity;
    lrt_plant_tick_kinematics(p, s, &f, foot, &com_velocity);
    return com_velocity;
}

int32_t lrt_plant_state_valid(const lrt_plant_state *s)
{
    int i;
    for (i = 0; i < 3; ++i) {
        if (!(isfinite(s->q[i]) && isfinite(s->dq[i]))) return 0;
    }
    return fabs(s->q[0]) <= LRT_PLANT_MAX_HEIGHT_M && fabs(s->dq[0]) <= LRT_PLANT_MAX_SPEED_MPS
           && fabs(s->dq[1]) <= LRT_PLANT_MAX_JOINT_RATE_RADPS && fabs(s->dq[2]) <= LRT_PLANT_MAX_JOINT_RATE_RADPS
           && isfinite(s->anchor_x);
}

void lrt_plant_init(lrt_plant_state *s, double y_b, double dy_b, const double q_joint[2])
{
    s->q[0] = y_b;
    s->q[1] = q_joint[0];
    s->q[2] = q_joint[1];
    s->dq[0] = dy_b;
    s->dq[1] = 0.0;
    s->dq[2] = 0.0;
    s->in_contact = 0;
    s->anchor_x = 0.0;
    lrt_leg_trig_eval(s->q, &s->trig);
    s->trig_age = 0;
}
