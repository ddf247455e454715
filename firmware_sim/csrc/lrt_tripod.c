/*
 * lrt_tripod.c -- the tripod's twelve degrees of freedom with ground contact,
 * RK4 substeps inside a tick (docs/tripod.md).
 *
 * Generalized velocities u = [v (3), omega (3), dq (6)]: the body CoM's
 * velocity and the body's angular velocity in body-frame components, the
 * joint rates. Every leg lies in a plane through the body axis, so each term
 * is computed in its leg's plane (2-D) and turned into body components by
 * one fixed rotation about the body axis. The equations are Kane's (the
 * virtual power of the inertial, gravity, contact and joint forces of the
 * body and the six segments); the mass matrix, a function of the joint
 * angles only, couples the legs through the body alone, which the solve uses:
 * each leg's 2x2 block is eliminated into the body's 6x6 (a Schur
 * complement), Cholesky there, then each leg back-substituted.
 */
#include "lrt_tripod.h"

#include <math.h>
#include <stddef.h>

#include "lrt_plant.h"
#include "lrt_turn.h"

enum {
    X_POS = 0, X_QUAT = 3, X_VEL = 7, X_RATE = 10, X_Q = 13, X_DQ = 19, X_SIZE = 25
};

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    const double x = a[1] * b[2] - a[2] * b[1];
    const double y = a[2] * b[0] - a[0] * b[2];
    const double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

/* Leg i's azimuth: the hip direction is (cos, 0, -sin) in the body frame. */
static void azimuth(int i, double *c, double *s)
{
    static const double half_sqrt3 = 0.86602540378443864676;
    *c = i == 0 ? 1.0 : -0.5;
    *s = i == 0 ? 0.0 : (i == 1 ? half_sqrt3 : -half_sqrt3);
}

/* Leg-frame in-plane (X inward, Y up) to body components: X x_i + Y y, x_i = (-c, 0, s). */
static void to_body(double c, double s, const double v[2], double out[3])
{
    out[0] = -c * v[0];
    out[1] = v[1];
    out[2] = s * v[0];
}

/* a x v for the joint axis a = -z of the leg frame, in the plane: (X, Y) -> (Y, -X). */
static void perp(const double v[2], double out[2])
{
    const double x = v[0];
    out[0] = v[1];
    out[1] = -x;
}

/* Body-to-world rotation (row-major) of a quaternion [w, x, y, z], normalised on the way. */
static void rotation(const double qt[4], double r[9])
{
    const double w = qt[0], x = qt[1], y = qt[2], z = qt[3];
    const double k = 2.0 / (w * w + x * x + y * y + z * z);
    r[0] = 1.0 - k * (y * y + z * z); r[1] = k * (x * y - w * z);       r[2] = k * (x * z + w * y);
    r[3] = k * (x * y + w * z);       r[4] = 1.0 - k * (x * x + z * z); r[5] = k * (y * z - w * x);
    r[6] = k * (x * z - w * y);       r[7] = k * (y * z + w * x);       r[8] = 1.0 - k * (x * x + y * y);
}

static void rotate(const double r[9], const double v[3], double out[3])
{
    out[0] = r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    out[1] = r[3] * v[0] + r[4] * v[1] + r[5] * v[2];
    out[2] = r[6] * v[0] + r[7] * v[1] + r[8] * v[2];
}

static void rotate_t(const double r[9], const double v[3], double out[3])
{
    out[0] = r[0] * v[0] + r[3] * v[1] + r[6] * v[2];
    out[1] = r[1] * v[0] + r[4] * v[1] + r[7] * v[2];
    out[2] = r[2] * v[0] + r[5] * v[1] + r[8] * v[2];
}

/* One leg at a state, in its plane (leg-frame X, Y; origin on the body axis at the CoM). */
typedef struct {
    double c, s;                 /* azimuth */
    double d[2][2];              /* unit directions of segments 1, 2 (hip to knee, knee to foot) */
    double hip[2], knee[2], foot[2], com[2][2];
    double w[2];                 /* angular rates of the segments relative to the body: dq1, dq1 + dq2 */
    double com_rate[2][2], foot_rate[2];   /* relative to the body */
    double com_bias[2][2];       /* relative accelerations with zero joint accelerations */
} leg_plane;

/* One leg's plane from the sines and cosines of its hip angle q1 and of q1 + q2. */
static void leg_geometry_at(const lrt_tripod_params *p, int i, double s1, double c1, double s12, double c12,
                            const double dq[2], leg_plane *g)
{
    const lrt_leg_params *l = &p->leg;
    const double lc1 = 0.5 * l->length_1, lc2 = 0.5 * l->length_2;
    double rate1[2], rate2[2];
    int k;
    azimuth(i, &g->c, &g->s);
    g->d[0][0] = -s1;
    g->d[0][1] = -c1;
    g->d[1][0] = -s12;
    g->d[1][1] = -c12;
    g->w[0] = dq[0];
    g->w[1] = dq[0] + dq[1];
    g->hip[0] = -p->hip_radius;
    g->hip[1] = 0.0;
    perp(g->d[0], rate1);
    perp(g->d[1], rate2);
    for (k = 0; k < 2; ++k) {
        g->knee[k] = g->hip[k] + l->length_1 * g->d[0][k];
        g->com[0][k] = g->hip[k] + lc1 * g->d[0][k];
        g->com[1][k] = g->knee[k] + lc2 * g->d[1][k];
        g->foot[k] = g->knee[k] + l->length_2 * g->d[1][k];
        rate1[k] *= g->w[0];
        rate2[k] *= g->w[1];
        g->com_rate[0][k] = lc1 * rate1[k];
        g->com_rate[1][k] = l->length_1 * rate1[k] + lc2 * rate2[k];
        g->foot_rate[k] = l->length_1 * rate1[k] + l->length_2 * rate2[k];
        g->com_bias[0][k] = -lc1 * g->w[0] * g->w[0] * g->d[0][k];
        g->com_bias[1][k] = -l->length_1 * g->w[0] * g->w[0] * g->d[0][k]
                            - lc2 * g->w[1] * g->w[1] * g->d[1][k];
    }
}

/* One leg's plane at joints q (rad), from libm (the fused engine's every evaluation). */
static void leg_geometry(const lrt_tripod_params *p, int i, const double q[2], const double dq[2],
                         leg_plane *g)
{
    leg_geometry_at(p, i, sin(q[0]), cos(q[0]), sin(q[0] + q[1]), cos(q[0] + q[1]), dq, g);
}

/* The sines and cosines of one leg's joints q (rad) from libm. */
static lrt_tripod_leg_trig leg_trig(const double q[2])
{
    lrt_tripod_leg_trig t;
    t.s1 = sin(q[0]);
    t.c1 = cos(q[0]);
    t.s12 = sin(q[0] + q[1]);
    t.c12 = cos(q[0] + q[1]);
    return t;
}

/* The fast engine's sines and cosines: t0's (each leg's, at the step's start) turned by the joints'
 * increments d (rad, [hip 0, knee 0, ...]): q1 by its own, q1 + q2 by their sum. */
static void turn_legs(const lrt_tripod_leg_trig t0[3], const double d[6], lrt_tripod_leg_trig out[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        lrt_turn_angle(t0[i].s1, t0[i].c1, d[2 * i], &out[i].s1, &out[i].c1);
        lrt_turn_angle(t0[i].s12, t0[i].c12, d[2 * i] + d[2 * i + 1], &out[i].s12, &out[i].c12);
    }
}

/* Leg i's plane at a state's joints: from the carried sines and cosines in the fast engine, libm's
 * in the fused one. */
static void state_leg_geometry(const lrt_tripod_params *p, const lrt_tripod_state *s, int i, leg_plane *g)
{
    if (p->engine == LRT_ENGINE_FUSED) {
        leg_geometry(p, i, s->q + 2 * i, s->dq + 2 * i, g);
    } else {
        const lrt_tripod_leg_trig *t = &s->trig[i];
        leg_geometry_at(p, i, t->s1, t->c1, t->s12, t->c12, s->dq + 2 * i, g);
    }
}

/* The friction spring's stretch (foot minus anchor, world), from nearby differences:
 * (p - p_a) + R B(F - F_a) + (R - R_a) B(F_a) - offset, and the anchor's world point. */
static void anchor_stretch(const double r[9], const double pos[3], const leg_plane *g,
                           const lrt_tripod_anchor *a, double world[3], double stretch[3])
{
    const double moved[2] = {g->foot[0] - a->foot[0], g->foot[1] - a->foot[1]};
    double b_moved[3], b_then[3], turn[3], then[3], dr[9];
    int k;
    to_body(g->c, g->s, moved, b_moved);
    to_body(g->c, g->s, a->foot, b_then);
    for (k = 0; k < 9; ++k) dr[k] = r[k] - a->attitude[k];
    rotate(r, b_moved, stretch);
    rotate(dr, b_then, turn);
    rotate(a->attitude, b_then, then);
    for (k = 0; k < 3; ++k) {
        stretch[k] += (pos[k] - a->body_position[k]) + turn[k] - a->offset[k];
        world[k] = a->body_position[k] + then[k] + a->offset[k];
    }
}

/* The foot force of one foot in a given mode (world), and what lrt_tripod_foot reports. */
static void foot_contact(const lrt_tripod_params *p, int i, const double r[9], const double pos[3],
                         const double vel_b[3], const double rate[3], const leg_plane *g, int32_t in_contact,
                         const lrt_tripod_anchor *anchor, lrt_tripod_foot *out)
{
    const lrt_tripod_foot_ground *ground = &p->foot[i];
    const double *n = p->ground_normal;
    double rho[3], rho_rate[3], v_b[3], w_rho[3];
    int k;
    to_body(g->c, g->s, g->foot, rho);
    to_body(g->c, g->s, g->foot_rate, rho_rate);
    cross3(rate, rho, w_rho);
    for (k = 0; k < 3; ++k) v_b[k] = vel_b[k] + w_rho[k] + rho_rate[k];
    rotate(r, rho, out->position);
    for (k = 0; k < 3; ++k) out->position[k] += pos[k];
    rotate(r, v_b, out->velocity);
    out->penetration = ground->height_offset - dot3(n, out->position);
    out->in_contact = in_contact;
    out->slipping = 0;
    for (k = 0; k < 3; ++k) out->force[k] = out->anchor[k] = 0.0;
    if (in_contact) {
        const double vn = dot3(n, out->velocity);
        double f_n = ground->contact_stiffness * out->penetration - ground->contact_damping * vn;
        double stretch[3], f_t[3], sn, ft2, bound;
        if (p->contact_law == LRT_CONTACT_KELVIN_VOIGT_CLIPPED && f_n < 0.0) f_n = 0.0;
        anchor_stretch(r, pos, g, anchor, out->anchor, stretch);
        sn = dot3(n, stretch);
        for (k = 0; k < 3; ++k) {
            f_t[k] = -ground->friction_stiffness * (stretch[k] - sn * n[k])
                     - ground->friction_damping * (out->velocity[k] - vn * n[k]);
        }
        ft2 = dot3(f_t, f_t);
        bound = ground->friction_coefficient * fabs(f_n);
        if (ft2 > bound * bound) {
            const double scale = bound / sqrt(ft2);
            for (k = 0; k < 3; ++k) f_t[k] *= scale;
            out->slipping = 1;
        }
        for (k = 0; k < 3; ++k) out->force[k] = f_n * n[k] + f_t[k];
    }
    {
        double f_b[3], x_i[3], z_i[3];
        rotate_t(r, out->force, f_b);
        x_i[0] = -g->c; x_i[1] = 0.0; x_i[2] = g->s;
        z_i[0] = -g->s; z_i[1] = 0.0; z_i[2] = -g->c;
        out->leg_frame_force[0] = dot3(f_b, x_i);
        out->leg_frame_force[1] = f_b[1];
        out->leg_frame_force[2] = dot3(f_b, z_i);
    }
}

/* Solve the SPD 6x6 a (row-major; its lower triangle is read and overwritten) for b in place:
 * a = L D L^T, no square roots. */
static void solve_spd6(double a[36], double b[6])
{
    double d[6], inv_d[6], ld[6];
    int i, j, k;
    for (j = 0; j < 6; ++j) {
        d[j] = a[6 * j + j];
        for (k = 0; k < j; ++k) {
            ld[k] = a[6 * j + k] * d[k];   /* L_jk d_k */
            d[j] -= a[6 * j + k] * ld[k];
        }
        inv_d[j] = 1.0 / d[j];
        for (i = j + 1; i < 6; ++i) {
            double t = a[6 * i + j];
            for (k = 0; k < j; ++k) t -= a[6 * i + k] * ld[k];
            a[6 * i + j] = t * inv_d[j];
        }
    }
    for (i = 0; i < 6; ++i) {
        double t = b[i];
        for (k = 0; k < i; ++k) t -= a[6 * i + k] * b[k];
        b[i] = t;
    }
    for (i = 5; i >= 0; --i) {
        double t = b[i] * inv_d[i];
        for (k = i + 1; k < 6; ++k) t -= a[6 * k + i] * b[k];
        b[i] = t;
    }
}

/* The inverse of a symmetric 3x3 (its lower triangle l00, l10, l11, l20, l21, l22) by its adjugate:
 * one division. out: the inverse's same six. */
static void inverse_sym3(const double l[6], double out[6])
{
    const double a = l[0], b = l[1], c = l[2], d = l[3], e = l[4], f = l[5];  /* [a b d; b c e; d e f] */
    const double i00 = c * f - e * e, i10 = d * e - b * f, i20 = b * e - c * d;
    const double inv_det = 1.0 / (a * i00 + b * i10 + d * i20);
    out[0] = i00 * inv_det;
    out[1] = i10 * inv_det;
    out[2] = (a * f - d * d) * inv_det;
    out[3] = i20 * inv_det;
    out[4] = (b * d - a * e) * inv_det;
    out[5] = (a * c - b * b) * inv_det;
}

/* A symmetric 3x3 (lower triangle, as inverse_sym3) times v. */
static void sym3_times(const double s[6], const double v[3], double out[3])
{
    out[0] = s[0] * v[0] + s[1] * v[1] + s[3] * v[2];
    out[1] = s[1] * v[0] + s[2] * v[1] + s[4] * v[2];
    out[2] = s[3] * v[0] + s[4] * v[1] + s[5] * v[2];
}

/* Solve the SPD 6x6 a (row-major; its lower triangle is read) for b in place by its 3x3 blocks: the
 * first block's inverse, the Schur complement's, each by its adjugate (two divisions instead of the
 * factorisation's six dependent ones; the fast engine). */
static void solve_spd6_blocks(const double a[36], double b[6])
{
    const double a11[6] = {a[0], a[6], a[7], a[12], a[13], a[14]};
    const double *r3 = a + 18, *r4 = a + 24, *r5 = a + 30;          /* A21's rows: a[6 * (3 + i) + j] */
    double i11[6], w[3][3], s[6], is[6], y[3], x2[3], t[3];
    int i;
    inverse_sym3(a11, i11);
    for (i = 0; i < 3; ++i) {                                        /* W = A21 A11^-1 */
        const double *r = a + 6 * (3 + i);
        sym3_times(i11, r, w[i]);
    }
    s[0] = a[21] - (w[0][0] * r3[0] + w[0][1] * r3[1] + w[0][2] * r3[2]);
    s[1] = a[27] - (w[1][0] * r3[0] + w[1][1] * r3[1] + w[1][2] * r3[2]);
    s[2] = a[28] - (w[1][0] * r4[0] + w[1][1] * r4[1] + w[1][2] * r4[2]);
    s[3] = a[33] - (w[2][0] * r3[0] + w[2][1] * r3[1] + w[2][2] * r3[2]);
    s[4] = a[34] - (w[2][0] * r4[0] + w[2][1] * r4[1] + w[2][2] * r4[2]);
    s[5] = a[35] - (w[2][0] * r5[0] + w[2][1] * r5[1] + w[2][2] * r5[2]);
    inverse_sym3(s, is);
    for (i = 0; i < 3; ++i) y[i] = b[3 + i] - (w[i][0] * b[0] + w[i][1] * b[1] + w[i][2] * b[2]);
    sym3_times(is, y, x2);
    for (i = 0; i < 3; ++i) t[i] = b[i] - (r3[i] * x2[0] + r4[i] * x2[1] + r5[i] * x2[2]);
    sym3_times(i11, t, b);
    for (i = 0; i < 3; ++i) b[3 + i] = x2[i];
}

/* The mass matrix's blocks: body 6x6 (a), each leg's joint 2x2 (dm), and each leg's body-joint
 * coupling, per joint, in the leg's frame, where only three of its six rows are not zero: the
 * CoM velocity's x and y and the angular velocity's z (bl[leg][joint] = those three). */
typedef struct {
    double a[36];
    double bl[3][2][3];
    double dm[3][4];
    double c[3], s[3];     /* each leg's azimuth */
} mass_blocks;

/* A leg-frame coupling column as body rows: v = x x_i + y y, omega = z z_i. */
static void coupling_column(double c, double s, const double bl[3], double out[6])
{
    out[0] = -c * bl[0];
    out[1] = bl[1];
    out[2] = s * bl[0];
    out[3] = -s * bl[2];
    out[4] = 0.0;
    out[5] = -c * bl[2];
}

static double dot2(const double a[2], const double b[2])
{
    return a[0] * b[0] + a[1] * b[1];
}

static void mass_matrix(const lrt_tripod_params *p, const leg_plane legs[3], mass_blocks *m)
{
    const lrt_leg_params *l = &p->leg;
    const double mass[2] = {l->mass_1, l->mass_2};
    const double inertia[2] = {l->inertia_1, l->inertia_2};
    const double total = p->body_mass + 3.0 * (l->mass_1 + l->mass_2);
    double first[3] = {0.0, 0.0, 0.0};
    int i, j, k;
    for (k = 0; k < 36; ++k) m->a[k] = 0.0;
    m->a[0] = m->a[7] = m->a[14] = total;
    m->a[21] = p->body_inertia[0];
    m->a[28] = p->body_inertia[1];
    m->a[35] = p->body_inertia[2];
    for (i = 0; i < 3; ++i) {
        const leg_plane *g = &legs[i];
        double lxx = 0.0, lyy = 0.0, lxy = 0.0, lzz = 0.0, moment[2] = {0.0, 0.0};
        double r_hip[2][2], r_knee[2], w1[2], w2[2], v[2], sigma1, sigma2;
        for (k = 0; k < 2; ++k) {
            const double x = g->com[k][0], y = g->com[k][1];
            const double dx = g->d[k][0], dy = g->d[k][1];
            const double ia = p->segment_axial_inertia[k], it = p->segment_third_inertia[k];
            lxx += mass[k] * y * y + ia * dx * dx + it * dy * dy;
            lyy += mass[k] * x * x + ia * dy * dy + it * dx * dx;
            lxy += -mass[k] * x * y + (ia - it) * dx * dy;
            lzz += mass[k] * (x * x + y * y) + inertia[k];
            moment[0] += mass[k] * x;
            moment[1] += mass[k] * y;
            r_hip[k][0] = g->com[k][0] - g->hip[0];
            r_hip[k][1] = g->com[k][1] - g->hip[1];
        }
        {
            const double c = g->c, s = g->s;
            m->a[21] += lxx * c * c + lzz * s * s;
            m->a[35] += lxx * s * s + lzz * c * c;
            m->a[23] += (lzz - lxx) * c * s;
            m->a[28] += lyy;
            m->a[22] += -c * lxy;
            m->a[29] += s * lxy;
        }
        {
            double mb[3];
            to_body(g->c, g->s, moment, mb);
            for (k = 0; k < 3; ++k) first[k] += mb[k];
        }
        r_knee[0] = g->com[1][0] - g->knee[0];
        r_knee[1] = g->com[1][1] - g->knee[1];
        for (k = 0; k < 2; ++k) {
            w1[k] = mass[0] * r_hip[0][k] + mass[1] * r_hip[1][k];
            w2[k] = mass[1] * r_knee[k];
        }
        sigma1 = mass[0] * dot2(g->com[0], r_hip[0]) + inertia[0] + mass[1] * dot2(g->com[1], r_hip[1])
                 + inertia[1];
        sigma2 = mass[1] * dot2(g->com[1], r_knee) + inertia[1];
        /* the joint axis is -z of the leg frame */
        perp(w1, v);
        m->bl[i][0][0] = v[0];
        m->bl[i][0][1] = v[1];
        m->bl[i][0][2] = -sigma1;
        perp(w2, v);
        m->bl[i][1][0] = v[0];
        m->bl[i][1][1] = v[1];
        m->bl[i][1][2] = -sigma2;
        m->c[i] = g->c;
        m->s[i] = g->s;
        m->dm[i][0] = mass[0] * dot2(r_hip[0], r_hip[0]) + inertia[0] + mass[1] * dot2(r_hip[1], r_hip[1])
                      + inertia[1];
        m->dm[i][1] = mass[1] * dot2(r_hip[1], r_knee) + inertia[1];
        m->dm[i][2] = m->dm[i][1];
        m->dm[i][3] = mass[1] * dot2(r_knee, r_knee) + inertia[1];
    }
    /* -[S]x above the diagonal, [S]x below: the body's first moment S of the segments */
    m->a[4] = first[2];  m->a[5] = -first[1];
    m->a[9] = -first[2]; m->a[11] = first[0];
    m->a[15] = first[1]; m->a[16] = -first[0];
    for (j = 0; j < 3; ++j) {
        for (k = 0; k < 3; ++k) {
            m->a[6 * (3 + k) + j] = m->a[6 * j + 3 + k];
        }
    }
    m->a[6 * 5 + 3] = m->a[6 * 3 + 5];
    m->a[6 * 4 + 3] = m->a[6 * 3 + 4];
    m->a[6 * 5 + 4] = m->a[6 * 4 + 5];
}

/* Body components to leg i's frame (x inward, y the body axis, z = x cross y) and back. */
static void body_to_leg(double c, double s, const double u[3], double out[3])
{
    const double x = -c * u[0] + s * u[2], z = -s * u[0] - c * u[2];
    out[0] = x;
    out[1] = u[1];
    out[2] = z;
}

static void leg_to_body(double c, double s, const double u[3], double out[3])
{
    const double x = -c * u[0] - s * u[2], z = s * u[0] - c * u[2];
    out[0] = x;
    out[1] = u[1];
    out[2] = z;
}

/* The generalized force: joint torques, gravity, the feet's forces, less the inertial bias.
 * Each leg's terms are formed in its own frame, where its points lie in the x-y plane and its
 * joint axis is -z, then turned into body components once. */
static void generalized_force(const lrt_tripod_params *p, const leg_plane legs[3], const double r[9],
                              const double vel[3], const double rate[3], const double tau[6],
                              const lrt_tripod_foot feet[3], double f[12])
{
    const lrt_leg_params *l = &p->leg;
    const double mass[2] = {l->mass_1, l->mass_2};
    const double inertia_joint[2] = {l->inertia_1, l->inertia_2};
    double gravity[3], wv[3], iw[3], gyro[3];
    int i, k, n;
    gravity[0] = -l->gravity * r[3];
    gravity[1] = -l->gravity * r[4];
    gravity[2] = -l->gravity * r[5];
    for (n = 0; n < 6; ++n) f[6 + n] = tau[n];
    cross3(rate, vel, wv);
    /* the body: m (omega x v - g) and omega x I omega */
    for (n = 0; n < 3; ++n) {
        f[n] = -p->body_mass * (wv[n] - gravity[n]);
        iw[n] = p->body_inertia[n] * rate[n];
    }
    cross3(rate, iw, gyro);
    for (n = 0; n < 3; ++n) f[3 + n] = -gyro[n];
    for (i = 0; i < 3; ++i) {
        const leg_plane *g = &legs[i];
        double w[3], base[3], force_sum[3] = {0.0, 0.0, 0.0}, moment_sum[3] = {0.0, 0.0, 0.0}, out[3];
        {
            double wv_l[3], g_l[3];
            body_to_leg(g->c, g->s, rate, w);
            body_to_leg(g->c, g->s, wv, wv_l);
            body_to_leg(g->c, g->s, gravity, g_l);
            for (n = 0; n < 3; ++n) base[n] = wv_l[n] - g_l[n];
        }
        for (k = 0; k < 2; ++k) {
            const double x = g->com[k][0], y = g->com[k][1];
            const double xd = g->com_rate[k][0], yd = g->com_rate[k][1];
            const double dx = g->d[k][0], dy = g->d[k][1];
            const double ia = p->segment_axial_inertia[k], it = p->segment_third_inertia[k];
            const double ixx = ia * dx * dx + it * dy * dy, iyy = ia * dy * dy + it * dx * dx;
            const double ixy = (ia - it) * dx * dy, izz = inertia_joint[k];
            const double wk = g->w[k];
            /* omega x rho, omega x (omega x rho), omega x rho' with rho = (x, y, 0) */
            const double t1[3] = {-w[2] * y, w[2] * x, w[0] * y - w[1] * x};
            double t2[3], beta[3], force[3], om[3], iom[3], gam[3], igam[3], torque[3];
            cross3(w, t1, t2);
            beta[0] = base[0] + t2[0] + 2.0 * (-w[2] * yd) + g->com_bias[k][0];
            beta[1] = base[1] + t2[1] + 2.0 * (w[2] * xd) + g->com_bias[k][1];
            beta[2] = base[2] + t2[2] + 2.0 * (w[0] * yd - w[1] * xd);
            for (n = 0; n < 3; ++n) force[n] = mass[k] * beta[n];
            /* the segment turns at omega + wk a, a = (0, 0, -1); its bias rate wk (omega x a) */
            om[0] = w[0];
            om[1] = w[1];
            om[2] = w[2] - wk;
            gam[0] = -wk * w[1];
            gam[1] = wk * w[0];
            iom[0] = ixx * om[0] + ixy * om[1];
            iom[1] = ixy * om[0] + iyy * om[1];
            iom[2] = izz * om[2];
            igam[0] = ixx * gam[0] + ixy * gam[1];
            igam[1] = ixy * gam[0] + iyy * gam[1];
            cross3(om, iom, torque);
            torque[0] += igam[0];
            torque[1] += igam[1];
            for (n = 0; n < 3; ++n) force_sum[n] += force[n];
            moment_sum[0] += y * force[2] + torque[0];
            moment_sum[1] += -x * force[2] + torque[1];
            moment_sum[2] += x * force[1] - y * force[0] + torque[2];
            /* joint rows: (a x (rho - origin)) . force + a . torque, for the joints up to this segment */
            f[6 + 2 * i] -= (y - g->hip[1]) * force[0] - (x - g->hip[0]) * force[1] - torque[2];
            if (k == 1) f[7 + 2 * i] -= (y - g->knee[1]) * force[0] - (x - g->knee[0]) * force[1] - torque[2];
        }
        for (n = 0; n < 3; ++n) force_sum[n] = -force_sum[n];
        for (n = 0; n < 3; ++n) moment_sum[n] = -moment_sum[n];
        if (feet[i].in_contact) {
            /* the foot's force, in the leg frame */
            const double *fl = feet[i].leg_frame_force;
            const double x = g->foot[0], y = g->foot[1];
            for (n = 0; n < 3; ++n) force_sum[n] += fl[n];
            moment_sum[0] += y * fl[2];
            moment_sum[1] += -x * fl[2];
            moment_sum[2] += x * fl[1] - y * fl[0];
            f[6 + 2 * i] += (y - g->hip[1]) * fl[0] - (x - g->hip[0]) * fl[1];
            f[7 + 2 * i] += (y - g->knee[1]) * fl[0] - (x - g->knee[0]) * fl[1];
        }
        leg_to_body(g->c, g->s, force_sum, out);
        for (n = 0; n < 3; ++n) f[n] += out[n];
        leg_to_body(g->c, g->s, moment_sum, out);
        for (n = 0; n < 3; ++n) f[3 + n] += out[n];
    }
}

/* M u' = f by the block structure: each leg's 2x2 eliminated into the body's 6x6. A leg's
 * update B D^-1 B^T lives in its frame's (v_x, v_y, omega_z) and is turned into body rows there. */
static void solve_blocks(const lrt_tripod_params *pr, mass_blocks *m, const double f[12], double ud[12])
{
    double rb[6];
    double dinv[3][4];
    double *a = m->a;
    int i, n;
    for (n = 0; n < 6; ++n) rb[n] = f[n];
    for (i = 0; i < 3; ++i) {
        const double *d = m->dm[i];
        const double (*bl)[3] = (const double (*)[3])m->bl[i];
        const double inv_det = 1.0 / (d[0] * d[3] - d[1] * d[2]);
        const double x0 = -m->c[i], x2 = m->s[i];     /* x_i, in v rows 0 and 2 */
        const double z0 = -m->s[i], z2 = -m->c[i];    /* z_i, in omega rows 3 and 5 */
        double w[3][2], sm[3][3], t[3];
        int p, q;
        dinv[i][0] = d[3] * inv_det;
        dinv[i][1] = -d[1] * inv_det;
        dinv[i][2] = -d[2] * inv_det;
        dinv[i][3] = d[0] * inv_det;
        for (p = 0; p < 3; ++p) {   /* w = B D^-1 */
            w[p][0] = bl[0][p] * dinv[i][0] + bl[1][p] * dinv[i][2];
            w[p][1] = bl[0][p] * dinv[i][1] + bl[1][p] * dinv[i][3];
            t[p] = w[p][0] * f[6 + 2 * i] + w[p][1] * f[7 + 2 * i];
        }
        for (p = 0; p < 3; ++p) {
            for (q = 0; q <= p; ++q) sm[p][q] = w[p][0] * bl[0][q] + w[p][1] * bl[1][q];
        }
        /* the lower triangle of A, all that the factorisation reads */
        a[0] -= sm[0][0] * x0 * x0;
        a[12] -= sm[0][0] * x2 * x0;
        a[14] -= sm[0][0] * x2 * x2;
        a[7] -= sm[1][1];
        a[6] -= sm[1][0] * x0;
        a[13] -= sm[1][0] * x2;
        a[21] -= sm[2][2] * z0 * z0;
        a[33] -= sm[2][2] * z2 * z0;
        a[35] -= sm[2][2] * z2 * z2;
        a[18] -= sm[2][0] * z0 * x0;
        a[20] -= sm[2][0] * z0 * x2;
        a[30] -= sm[2][0] * z2 * x0;
        a[32] -= sm[2][0] * z2 * x2;
        a[19] -= sm[2][1] * z0;
        a[31] -= sm[2][1] * z2;
        rb[0] -= t[0] * x0;
        rb[2] -= t[0] * x2;
        rb[1] -= t[1];
        rb[3] -= t[2] * z0;
        rb[5] -= t[2] * z2;
    }
    if (pr->engine == LRT_ENGINE_FUSED) {
        solve_spd6(m->a, rb);
    } else {
        solve_spd6_blocks(m->a, rb);
    }
    for (n = 0; n < 6; ++n) ud[n] = rb[n];
    for (i = 0; i < 3; ++i) {
        const double (*bl)[3] = (const double (*)[3])m->bl[i];
        const double lx = -m->c[i] * rb[0] + m->s[i] * rb[2], ly = rb[1];
        const double lz = -m->s[i] * rb[3] - m->c[i] * rb[5];
        const double r0 = f[6 + 2 * i] - (bl[0][0] * lx + bl[0][1] * ly + bl[0][2] * lz);
        const double r1 = f[7 + 2 * i] - (bl[1][0] * lx + bl[1][1] * ly + bl[1][2] * lz);
        ud[6 + 2 * i] = dinv[i][0] * r0 + dinv[i][1] * r1;
        ud[7 + 2 * i] = dinv[i][2] * r0 + dinv[i][3] * r1;
    }
}

/* Everything one evaluation needs from a state vector. */
typedef struct {
    double r[9];
    leg_plane legs[3];
    lrt_tripod_foot feet[3];
} evaluation;

/* The rotation and each leg's plane at a state vector: all the trigonometry of an evaluation
 * (trig: the joints' sines and cosines in the fast engine; the fused engine's are libm's). */
static void geometry(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig trig[3], evaluation *e)
{
    int i;
    rotation(x + X_QUAT, e->r);
    if (p->engine == LRT_ENGINE_FUSED) {
        for (i = 0; i < 3; ++i) leg_geometry(p, i, x + X_Q + 2 * i, x + X_DQ + 2 * i, &e->legs[i]);
    } else {
        for (i = 0; i < 3; ++i) {
            leg_geometry_at(p, i, trig[i].s1, trig[i].c1, trig[i].s12, trig[i].c12, x + X_DQ + 2 * i, &e->legs[i]);
        }
    }
}

/* The feet's forces in the modes given, on the geometry already in e. */
static void contacts(const lrt_tripod_params *p, const double x[X_SIZE], const int32_t mode[3],
                     const lrt_tripod_anchor anchor[3], evaluation *e)
{
    int i;
    for (i = 0; i < 3; ++i) {
        foot_contact(p, i, e->r, x + X_POS, x + X_VEL, x + X_RATE, &e->legs[i], mode[i], &anchor[i], &e->feet[i]);
    }
}

/* The feet's forces only (a foot in the air has none: where it is is not needed). */
static void contact_forces(const lrt_tripod_params *p, const double x[X_SIZE], const int32_t mode[3],
                           const lrt_tripod_anchor anchor[3], evaluation *e)
{
    int i;
    for (i = 0; i < 3; ++i) {
        if (mode[i]) {
            foot_contact(p, i, e->r, x + X_POS, x + X_VEL, x + X_RATE, &e->legs[i], mode[i], &anchor[i], &e->feet[i]);
        } else {
            e->feet[i].in_contact = 0;
        }
    }
}

static void evaluate(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig trig[3],
                     const int32_t mode[3], const lrt_tripod_anchor anchor[3], evaluation *e)
{
    geometry(p, x, trig, e);
    contacts(p, x, mode, anchor, e);
}

/* dx/dt at x, evaluated into e (its geometry computed first unless `geometry_known`). */
/* The torque of joint n's mechanical stop at angle q (rad) and rate dq: a one-sided spring-damper
 * beyond joint_min or joint_max that pushes the joint back and never pulls it. */
static double stop_torque(const lrt_tripod_params *p, int n, double q, double dq)
{
    const int j = n % 2;
    if (q > p->joint_max[j]) {
        const double t = -p->stop_stiffness * (q - p->joint_max[j]) - p->stop_damping * dq;
        return t < 0.0 ? t : 0.0;
    }
    if (q < p->joint_min[j]) {
        const double t = -p->stop_stiffness * (q - p->joint_min[j]) - p->stop_damping * dq;
        return t > 0.0 ? t : 0.0;
    }
    return 0.0;
}

/* The ground's force on the body (world, N) at position pos, rotation r, body-frame velocity vel and
 * rate, and its moment about the CoM (body frame): the sum over the rim points (lrt_tripod.h). */
static void body_contact(const lrt_tripod_params *p, const double pos[3], const double r[9], const double vel[3],
                         const double rate[3], double force_world[3], double force_body[3], double moment_body[3],
                         double *normal_sum, double *lowest)
{
    const double *nrm = p->ground_normal;
    const lrt_tripod_foot_ground *g = &p->body_ground;
    const double reach = sqrt(p->body_radius * p->body_radius + 0.25 * p->body_height * p->body_height);
    const double centre = dot3(nrm, pos);
    int j, n;
    for (n = 0; n < 3; ++n) force_world[n] = force_body[n] = moment_body[n] = 0.0;
    *normal_sum = 0.0;
    *lowest = centre - reach;
    if (p->body_radius <= 0.0 || centre > reach) return;  /* no point can reach the ground: nothing to add */
    *lowest = INFINITY;
    for (j = 0; j < LRT_TRIPOD_BODY_POINTS; ++j) {
        const double a = 6.283185307179586 * (double)(j % LRT_TRIPOD_BODY_RIM_POINTS) / LRT_TRIPOD_BODY_RIM_POINTS;
        const double c[3] = {p->body_radius * cos(a), (j < LRT_TRIPOD_BODY_RIM_POINTS ? -0.5 : 0.5) * p->body_height,
                             -p->body_radius * sin(a)};
        double rc[3], wc[3], vb[3], vw[3], f[3], fb[3], m[3], vt[3];
        double height, vn, fn, speed_t, ft;
        rotate(r, c, rc);
        height = centre + dot3(nrm, rc);
        if (height < *lowest) *lowest = height;
        if (height >= 0.0) continue;
        cross3(rate, c, wc);
        for (n = 0; n < 3; ++n) vb[n] = vel[n] + wc[n];
        rotate(r, vb, vw);
        vn = dot3(nrm, vw);
        fn = -g->contact_stiffness * height - g->contact_damping * vn;
        if (fn <= 0.0) continue;                                  /* clipped: the body is never pulled */
        for (n = 0; n < 3; ++n) vt[n] = vw[n] - vn * nrm[n];
        speed_t = sqrt(dot3(vt, vt));
        ft = g->friction_damping * speed_t;
        if (ft > g->friction_coefficient * fn) ft = g->friction_coefficient * fn;
        for (n = 0; n < 3; ++n) f[n] = fn * nrm[n] - (speed_t > 0.0 ? ft * vt[n] / speed_t : 0.0);
        rotate_t(r, f, fb);
        cross3(c, fb, m);
        for (n = 0; n < 3; ++n) {
            force_world[n] += f[n];
            force_body[n] += fb[n];
            moment_body[n] += m[n];
        }
        *normal_sum += fn;
    }
}

void lrt_tripod_body_contact(const lrt_tripod_params *p, const lrt_tripod_state *s, double force[3],
                             double *normal_force, double *lowest)
{
    double r[9], fb[3], mb[3];
    rotation(s->attitude, r);
    body_contact(p, s->position, r, s->velocity, s->rate, force, fb, mb, normal_force, lowest);
}

static void derivative(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig trig[3],
                       const int32_t mode[3], const lrt_tripod_anchor anchor[3], const double tau[6], evaluation *e,
                       int geometry_known, double dx[X_SIZE])
{
    mass_blocks m;
    double f[12], ud[12], joint_tau[6];
    const double *qt = x + X_QUAT, *w = x + X_RATE;
    int n;
    if (!geometry_known) geometry(p, x, trig, e);
    contact_forces(p, x, mode, anchor, e);
    mass_matrix(p, e->legs, &m);
    for (n = 0; n < 6; ++n) joint_tau[n] = tau[n] + stop_torque(p, n, x[X_Q + n], x[X_DQ + n]);
    generalized_force(p, e->legs, e->r, x + X_VEL, w, joint_tau, e->feet, f);
    {
        double fw[3], fb[3], mb[3], fn, low;
        body_contact(p, x + X_POS, e->r, x + X_VEL, w, fw, fb, mb, &fn, &low);
        for (n = 0; n < 3; ++n) {
            f[n] += fb[n];
            f[3 + n] += mb[n];
        }
    }
    solve_blocks(p, &m, f, ud);
    rotate(e->r, x + X_VEL, dx + X_POS);
    dx[X_QUAT + 0] = -0.5 * (qt[1] * w[0] + qt[2] * w[1] + qt[3] * w[2]);
    dx[X_QUAT + 1] = 0.5 * (qt[0] * w[0] + qt[2] * w[2] - qt[3] * w[1]);
    dx[X_QUAT + 2] = 0.5 * (qt[0] * w[1] + qt[3] * w[0] - qt[1] * w[2]);
    dx[X_QUAT + 3] = 0.5 * (qt[0] * w[2] + qt[1] * w[1] - qt[2] * w[0]);
    for (n = 0; n < 6; ++n) dx[X_VEL + n] = ud[n];
    for (n = 0; n < 6; ++n) {
        dx[X_Q + n] = x[X_DQ + n];
        dx[X_DQ + n] = ud[6 + n];
    }
}

static void pack(const lrt_tripod_state *s, double x[X_SIZE])
{
    int n;
    for (n = 0; n < 3; ++n) {
        x[X_POS + n] = s->position[n];
        x[X_VEL + n] = s->velocity[n];
        x[X_RATE + n] = s->rate[n];
    }
    for (n = 0; n < 4; ++n) x[X_QUAT + n] = s->attitude[n];
    for (n = 0; n < 6; ++n) {
        x[X_Q + n] = s->q[n];
        x[X_DQ + n] = s->dq[n];
    }
}

static void unpack(const double x[X_SIZE], lrt_tripod_state *s)
{
    int n;
    for (n = 0; n < 3; ++n) {
        s->position[n] = x[X_POS + n];
        s->velocity[n] = x[X_VEL + n];
        s->rate[n] = x[X_RATE + n];
    }
    for (n = 0; n < 4; ++n) s->attitude[n] = x[X_QUAT + n];
    for (n = 0; n < 6; ++n) {
        s->q[n] = x[X_Q + n];
        s->dq[n] = x[X_DQ + n];
    }
}

/* The stage's sines and cosines (fast engine): t0's turned by the joints' part of a * k. */
static void stage_trig(const lrt_tripod_params *p, const lrt_tripod_leg_trig t0[3], double a, const double k[X_SIZE],
                       lrt_tripod_leg_trig out[3])
{
    double d[6];
    int n;
    if (p->engine == LRT_ENGINE_FUSED) return;
    for (n = 0; n < 6; ++n) d[n] = a * k[X_Q + n];
    turn_legs(t0, d, out);
}

/* One RK4 step of length h from x in the modes given (`known`: x's geometry, or NULL; t0: x's
 * sines and cosines, and t_out the end's, in the fast engine); the end state's attitude
 * quaternion renormalised. */
static void rk4_step(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig t0[3], evaluation *known,
                     const int32_t mode[3], const lrt_tripod_anchor anchor[3], const double tau[6], double h,
                     double out[X_SIZE], lrt_tripod_leg_trig t_out[3])
{
    double k1[X_SIZE], k2[X_SIZE], k3[X_SIZE], k4[X_SIZE], xt[X_SIZE], step[X_SIZE], norm;
    lrt_tripod_leg_trig tt[3];
    evaluation scratch;
    int n;
    if (known != NULL) {
        derivative(p, x, t0, mode, anchor, tau, known, 1, k1);
    } else {
        derivative(p, x, t0, mode, anchor, tau, &scratch, 0, k1);
    }
    for (n = 0; n < X_SIZE; ++n) xt[n] = x[n] + 0.5 * h * k1[n];
    stage_trig(p, t0, 0.5 * h, k1, tt);
    derivative(p, xt, tt, mode, anchor, tau, &scratch, 0, k2);
    for (n = 0; n < X_SIZE; ++n) xt[n] = x[n] + 0.5 * h * k2[n];
    stage_trig(p, t0, 0.5 * h, k2, tt);
    derivative(p, xt, tt, mode, anchor, tau, &scratch, 0, k3);
    for (n = 0; n < X_SIZE; ++n) xt[n] = x[n] + h * k3[n];
    stage_trig(p, t0, h, k3, tt);
    derivative(p, xt, tt, mode, anchor, tau, &scratch, 0, k4);
    for (n = 0; n < X_SIZE; ++n) {
        step[n] = h / 6.0 * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n]);
        out[n] = x[n] + step[n];
    }
    if (p->engine != LRT_ENGINE_FUSED) turn_legs(t0, step + X_Q, t_out);
    norm = sqrt(out[X_QUAT] * out[X_QUAT] + out[X_QUAT + 1] * out[X_QUAT + 1] + out[X_QUAT + 2] * out[X_QUAT + 2]
                + out[X_QUAT + 3] * out[X_QUAT + 3]);
    for (n = 0; n < 4; ++n) out[X_QUAT + n] /= norm;
}

/* Each foot's height above its ground along the normal (m), from a state's geometry. */
static void heights_of(const lrt_tripod_params *p, const double x[X_SIZE], const evaluation *e, double height[3])
{
    int i, k;
    for (i = 0; i < 3; ++i) {
        double rho[3], world[3];
        to_body(e->legs[i].c, e->legs[i].s, e->legs[i].foot, rho);
        rotate(e->r, rho, world);
        for (k = 0; k < 3; ++k) world[k] += x[X_POS + k];
        height[i] = dot3(p->ground_normal, world) - p->foot[i].height_offset;
    }
}

/* Each foot's height above its ground along the normal (m) at a state vector. */
static void foot_heights(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig trig[3],
                         double height[3])
{
    evaluation e;
    geometry(p, x, trig, &e);
    heights_of(p, x, &e, height);
}

/* How far a foot is beyond its mode (> 0: it calls for the other mode), as lrt_plant's leaves_mode. */
static double beyond_mode(int32_t in_contact, double height)
{
    return in_contact ? height : -height;
}

enum { MAX_EVENTS_PER_SUBSTEP = 12, EVENT_ITERATIONS = 20 };

/* The largest beyond_mode over the feet in `which` at a state vector. */
static double first_event(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig trig[3],
                          const int32_t mode[3], const int which[3])
{
    double h[3], worst = -HUGE_VAL;
    int i;
    foot_heights(p, x, trig, h);
    for (i = 0; i < 3; ++i) {
        if (which[i]) {
            const double b = beyond_mode(mode[i], h[i]);
            if (b > worst) worst = b;
        }
    }
    return worst;
}

/* lrt_plant's locate_event on the earliest of the feet that left their mode over the step. */
static double locate_event(const lrt_tripod_params *p, const double x[X_SIZE], const lrt_tripod_leg_trig t0[3],
                           const int32_t mode[3], const lrt_tripod_anchor anchor[3], const double tau[6], double h,
                           const int which[3], double f0, double f1, double out[X_SIZE], lrt_tripod_leg_trig t_out[3])
{
    double lo = 0.0, flo = f0, hi = 1.0, fhi = f1, theta = 1.0;
    int it, side = 0, n;
    if (!(f0 < 0.0)) {
        /* A foot is at or past its boundary already at the step's start (switched there within
         * the tolerance): the event is now, and nothing is integrated. */
        for (n = 0; n < X_SIZE; ++n) out[n] = x[n];
        for (n = 0; n < 3; ++n) t_out[n] = t0[n];
        return 0.0;
    }
    for (it = 0; it < EVENT_ITERATIONS; ++it) {
        double fm;
        theta = lo + (hi - lo) * flo / (flo - fhi);
        if (!(theta > lo && theta <= hi)) theta = 0.5 * (lo + hi);  /* never outside the bracket */
        rk4_step(p, x, t0, NULL, mode, anchor, tau, theta * h, out, t_out);
        fm = first_event(p, out, t_out, mode, which);
        if (fabs(fm) < LRT_EVENT_TOLERANCE_M) break;
        if (fm > 0.0) {
            hi = theta;
            fhi = fm;
            if (side == 1) flo *= 0.5;
            side = 1;
        } else {
            lo = theta;
            flo = fm;
            if (side == -1) fhi *= 0.5;
            side = -1;
        }
    }
    return theta;
}

static void normalise_attitude(lrt_tripod_state *s)
{
    const double *q = s->attitude;
    const double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    int n;
    for (n = 0; n < 4; ++n) s->attitude[n] /= norm;
}

/* Anchor foot i's friction spring where the foot is now, plus a world offset. */
static void set_anchor(lrt_tripod_state *s, int i, const evaluation *e, const double offset[3])
{
    lrt_tripod_anchor *a = &s->anchor[i];
    int k;
    for (k = 0; k < 3; ++k) {
        a->body_position[k] = s->position[k];
        a->offset[k] = offset[k];
    }
    for (k = 0; k < 9; ++k) a->attitude[k] = e->r[k];
    a->foot[0] = e->legs[i].foot[0];
    a->foot[1] = e->legs[i].foot[1];
}

/* Switch foot i's mode: a touchdown anchors its friction spring where the foot is. */
static void switch_mode(const lrt_tripod_params *p, lrt_tripod_state *s, int i)
{
    s->in_contact[i] = !s->in_contact[i];
    if (s->in_contact[i]) {
        const double none[3] = {0.0, 0.0, 0.0};
        double x[X_SIZE];
        evaluation e;
        pack(s, x);
        geometry(p, x, s->trig, &e);
        set_anchor(s, i, &e, none);
    }
}

/* Feet slipping at a substep's end: drag each anchor so that the spring-damper gives the bound.
 * `e`: the geometry of the state (its contacts are computed here). */
static void drag_anchors(const lrt_tripod_params *p, lrt_tripod_state *s, const double x[X_SIZE], evaluation *e)
{
    int i, k;
    contacts(p, x, s->in_contact, s->anchor, e);
    for (i = 0; i < 3; ++i) {
        const lrt_tripod_foot_ground *ground = &p->foot[i];
        const lrt_tripod_foot *foot = &e->feet[i];
        const double *n = p->ground_normal;
        if (!s->in_contact[i] || ground->friction_stiffness <= 0.0 || !foot->slipping) continue;
        {
            const double fn = dot3(n, foot->force), vn = dot3(n, foot->velocity);
            double offset[3];
            for (k = 0; k < 3; ++k) {
                const double f_t = foot->force[k] - fn * n[k];
                const double v_t = foot->velocity[k] - vn * n[k];
                offset[k] = (f_t + ground->friction_damping * v_t) / ground->friction_stiffness;
            }
            set_anchor(s, i, e, offset);   /* the foot is at p + R B(F): the new anchor, decomposed */
        }
    }
}

void lrt_tripod_feet(const lrt_tripod_params *p, const lrt_tripod_state *s, lrt_tripod_foot feet[3])
{
    double x[X_SIZE];
    evaluation e;
    int i;
    pack(s, x);
    evaluate(p, x, s->trig, s->in_contact, s->anchor, &e);
    for (i = 0; i < 3; ++i) feet[i] = e.feet[i];
}

void lrt_tripod_accelerations(const lrt_tripod_params *p, const lrt_tripod_state *s, const double tau[6],
                              double dv[3], double domega[3], double ddq[6])
{
    double x[X_SIZE], dx[X_SIZE];
    evaluation e;
    int n;
    pack(s, x);
    derivative(p, x, s->trig, s->in_contact, s->anchor, tau, &e, 0, dx);
    for (n = 0; n < 3; ++n) {
        dv[n] = dx[X_VEL + n];
        domega[n] = dx[X_RATE + n];
    }
    for (n = 0; n < 6; ++n) ddq[n] = dx[X_DQ + n];
}

void lrt_tripod_advance(const lrt_tripod_params *p, lrt_tripod_state *s, const double tau[6])
{
    const double h = p->tick_s / (double)p->substeps;
    int32_t step;
    double heights[3], x[X_SIZE];
    evaluation buffers[2];
    evaluation *here = &buffers[0], *end = &buffers[1];   /* the state's geometry, the step end's */
    const int fast = p->engine != LRT_ENGINE_FUSED;
    if (fast && s->trig_age >= LRT_PLANT_TRIG_RESYNC_TICKS) {
        int i;
        for (i = 0; i < 3; ++i) s->trig[i] = leg_trig(s->q + 2 * i);
        s->trig_age = 0;
    }
    for (step = 0; step < p->substeps; ++step) {
        double remaining = h;
        int events = 0, i, touching = 0;
        pack(s, x);
        if (step == 0) geometry(p, x, s->trig, here);   /* afterwards each step leaves its end's geometry here */
        heights_of(p, x, here, heights);
        /* A state placed beyond its mode from outside (a reset) changes mode; a foot switched at
         * an event sits within the tolerance of its boundary and keeps the mode it was given. */
        for (i = 0; i < 3; ++i) {
            if (beyond_mode(s->in_contact[i], heights[i]) > LRT_EVENT_TOLERANCE_M) switch_mode(p, s, i);
        }
        while (remaining > 0.0) {
            double x1[X_SIZE], h1[3];
            lrt_tripod_leg_trig t1[3];
            int which[3], any = 0;
            pack(s, x);
            rk4_step(p, x, s->trig, here, s->in_contact, s->anchor, tau, remaining, x1, t1);
            geometry(p, x1, t1, end);
            heights_of(p, x1, end, h1);
            for (i = 0; i < 3; ++i) {
                which[i] = beyond_mode(s->in_contact[i], h1[i]) > 0.0;
                any |= which[i];
            }
            if (events < MAX_EVENTS_PER_SUBSTEP && any) {
                /* Stop at the first touchdown or liftoff, change those feet's modes, integrate the rest. */
                const double f0 = first_event(p, x, s->trig, s->in_contact, which);
                const double f1 = first_event(p, x1, t1, s->in_contact, which);
                const double theta = locate_event(p, x, s->trig, s->in_contact, s->anchor, tau, remaining,
                                                  which, f0, f1, x1, t1);
                double hm[3], vn[3];
                int located = -1;
                double worst = -HUGE_VAL;
                unpack(x1, s);
                if (fast) for (i = 0; i < 3; ++i) s->trig[i] = t1[i];
                evaluate(p, x1, s->trig, s->in_contact, s->anchor, here);
                heights_of(p, x1, here, hm);
                for (i = 0; i < 3; ++i) {
                    vn[i] = dot3(p->ground_normal, here->feet[i].velocity);
                    if (which[i] && beyond_mode(s->in_contact[i], hm[i]) > worst) {
                        worst = beyond_mode(s->in_contact[i], hm[i]);
                        located = i;
                    }
                }
                remaining -= theta * remaining;
                for (i = 0; i < 3; ++i) {
                    /* the located foot, and any other at its boundary moving across it */
                    const double rate_out = s->in_contact[i] ? vn[i] : -vn[i];
                    if (i == located
                        || (beyond_mode(s->in_contact[i], hm[i]) > -LRT_EVENT_TOLERANCE_M && rate_out > 0.0)) {
                        switch_mode(p, s, i);
                    }
                }
                ++events;
            } else {
                evaluation *t = here;
                unpack(x1, s);
                if (fast) for (i = 0; i < 3; ++i) s->trig[i] = t1[i];
                here = end;
                end = t;
                remaining = 0.0;
            }
        }
        for (i = 0; i < 3; ++i) touching |= s->in_contact[i];
        if (touching) {
            pack(s, x);
            drag_anchors(p, s, x, here);
        }
    }
    if (fast) {
        ++s->trig_age;
    } else {
        /* the fused engine reads libm's at every evaluation; the state's are kept libm's of q too, so
         * that the fast engine (or lrt_tripod_feet and the others under it) may take the state over */
        int i;
        for (i = 0; i < 3; ++i) s->trig[i] = leg_trig(s->q + 2 * i);
        s->trig_age = 0;
    }
}

void lrt_tripod_energy(const lrt_tripod_params *p, const lrt_tripod_state *s, double *kinetic,
                       double *potential, double *contact_springs)
{
    const lrt_leg_params *l = &p->leg;
    const double mass[2] = {l->mass_1, l->mass_2};
    double x[X_SIZE], u[12], mu[12];
    evaluation e;
    mass_blocks m;
    int i, j, k, n;
    pack(s, x);
    evaluate(p, x, s->trig, s->in_contact, s->anchor, &e);
    mass_matrix(p, e.legs, &m);
    for (n = 0; n < 3; ++n) {
        u[n] = s->velocity[n];
        u[3 + n] = s->rate[n];
    }
    for (n = 0; n < 6; ++n) u[6 + n] = s->dq[n];
    for (j = 0; j < 6; ++j) {
        mu[j] = 0.0;
        for (k = 0; k < 6; ++k) mu[j] += m.a[6 * j + k] * u[k];
    }
    for (i = 0; i < 3; ++i) {
        for (k = 0; k < 2; ++k) {
            double column[6];
            coupling_column(m.c[i], m.s[i], m.bl[i][k], column);
            for (j = 0; j < 6; ++j) mu[j] += column[j] * u[6 + 2 * i + k];
            mu[6 + 2 * i + k] = dot3(column, u) + dot3(column + 3, u + 3)
                                + m.dm[i][2 * k] * u[6 + 2 * i] + m.dm[i][2 * k + 1] * u[7 + 2 * i];
        }
    }
    *kinetic = 0.0;
    for (n = 0; n < 12; ++n) *kinetic += 0.5 * u[n] * mu[n];
    {
        double height_moment = p->body_mass * s->position[1];
        for (i = 0; i < 3; ++i) {
            for (k = 0; k < 2; ++k) {
                double rho[3], world[3];
                to_body(e.legs[i].c, e.legs[i].s, e.legs[i].com[k], rho);
                rotate(e.r, rho, world);
                height_moment += mass[k] * (s->position[1] + world[1]);
            }
        }
        *potential = l->gravity * height_moment;
    }
    *contact_springs = 0.0;
    for (i = 0; i < 3; ++i) {
        if (s->in_contact[i]) {
            const double pen = e.feet[i].penetration;
            *contact_springs += 0.5 * p->foot[i].contact_stiffness * pen * pen;
        }
    }
}

void lrt_tripod_com(const lrt_tripod_params *p, const lrt_tripod_state *s, double position[3], double velocity[3])
{
    const lrt_leg_params *l = &p->leg;
    const double mass[2] = {l->mass_1, l->mass_2};
    const double total = p->body_mass + 3.0 * (l->mass_1 + l->mass_2);
    double r[9], pos_b[3] = {0.0, 0.0, 0.0}, vel_b[3];
    int i, k, n;
    rotation(s->attitude, r);
    for (n = 0; n < 3; ++n) vel_b[n] = total * s->velocity[n];
    for (i = 0; i < 3; ++i) {
        leg_plane g;
        state_leg_geometry(p, s, i, &g);
        for (k = 0; k < 2; ++k) {
            double rho[3], rho_rate[3], w_rho[3];
            to_body(g.c, g.s, g.com[k], rho);
            to_body(g.c, g.s, g.com_rate[k], rho_rate);
            cross3(s->rate, rho, w_rho);
            for (n = 0; n < 3; ++n) {
                pos_b[n] += mass[k] * rho[n];
                vel_b[n] += mass[k] * (w_rho[n] + rho_rate[n]);
            }
        }
    }
    rotate(r, pos_b, position);
    rotate(r, vel_b, velocity);
    for (n = 0; n < 3; ++n) {
        position[n] = s->position[n] + position[n] / total;
        velocity[n] /= total;
    }
}

void lrt_tripod_points(const lrt_tripod_params *p, const lrt_tripod_state *s, double points[3][3][3])
{
    double r[9];
    int i, k, n;
    rotation(s->attitude, r);
    for (i = 0; i < 3; ++i) {
        leg_plane g;
        const double *plane[3];
        state_leg_geometry(p, s, i, &g);
        plane[0] = g.hip;
        plane[1] = g.knee;
        plane[2] = g.foot;
        for (k = 0; k < 3; ++k) {
            double rho[3];
            to_body(g.c, g.s, plane[k], rho);
            rotate(r, rho, points[i][k]);
            for (n = 0; n < 3; ++n) points[i][k][n] += s->position[n];
        }
    }
}

int32_t lrt_tripod_state_valid(const lrt_tripod_state *s)
{
    int n, i;
    double speed2 = 0.0, rate2 = 0.0;
    for (n = 0; n < 3; ++n) {
        if (!(isfinite(s->position[n]) && isfinite(s->velocity[n]) && isfinite(s->rate[n]))) return 0;
        for (i = 0; i < 3; ++i) {
            if (!(isfinite(s->anchor[i].body_position[n]) && isfinite(s->anchor[i].offset[n]))) return 0;
        }
        speed2 += s->velocity[n] * s->velocity[n];
        rate2 += s->rate[n] * s->rate[n];
    }
    for (n = 0; n < 4; ++n) {
        if (!isfinite(s->attitude[n])) return 0;
    }
    for (n = 0; n < 6; ++n) {
        if (!(isfinite(s->q[n]) && isfinite(s->dq[n]))) return 0;
        if (fabs(s->dq[n]) > LRT_PLANT_MAX_JOINT_RATE_RADPS) return 0;
    }
    {
        const double *q = s->attitude;
        const double norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (!(fabs(norm2 - 1.0) <= 1e-6)) return 0;
    }
    return fabs(s->position[1]) <= LRT_PLANT_MAX_HEIGHT_M && speed2 <= LRT_PLANT_MAX_SPEED_MPS * LRT_PLANT_MAX_SPEED_MPS
           && rate2 <= LRT_TRIPOD_MAX_RATE_RADPS * LRT_TRIPOD_MAX_RATE_RADPS;
}

void lrt_tripod_init(lrt_tripod_state *s, const double position[3], const double attitude[4],
                     const double world_velocity[3], const double rate[3], const double q[6])
{
    double r[9];
    int i, n;
    for (n = 0; n < 4; ++n) s->attitude[n] = attitude[n];
    if (!(attitude[0] * attitude[0] + attitude[1] * attitude[1] + attitude[2] * attitude[2]
          + attitude[3] * attitude[3] > 0.0)) {
        s->attitude[0] = NAN;   /* no attitude: lrt_tripod_state_valid() says so */
    } else {
        normalise_attitude(s);
    }
    rotation(s->attitude, r);
    rotate_t(r, world_velocity, s->velocity);
    for (n = 0; n < 3; ++n) {
        s->position[n] = position[n];
        s->rate[n] = rate[n];
    }
    for (n = 0; n < 6; ++n) {
        s->q[n] = q[n];
        s->dq[n] = 0.0;
    }
    s->trig_age = 0;
    for (i = 0; i < 3; ++i) {
        lrt_tripod_anchor *a = &s->anchor[i];
        s->trig[i] = leg_trig(s->q + 2 * i);
        s->in_contact[i] = 0;
        for (n = 0; n < 3; ++n) {
            a->body_position[n] = 0.0;
            a->offset[n] = 0.0;
        }
        for (n = 0; n < 9; ++n) a->attitude[n] = (n % 4 == 0) ? 1.0 : 0.0;
        a->foot[0] = a->foot[1] = 0.0;
    }
}
