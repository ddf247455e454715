/*
 * lrt_impedance.c -- Eqs. (9)-(14), saturation, guards, gain-table CRC.
 */
#include "lrt_impedance.h"

#include <math.h>
#include <stdbool.h>

#include "lrt_bounds.h"

/* lrt_gains_crc32 reads the gains as an array of doubles: no other member, no padding. */
typedef char lrt_gains_are_doubles[((sizeof(lrt_impedance_gains) % sizeof(double)) == 0u) ? 1 : -1];

double lrt_filter_drive_force(int32_t force_convention, double f_imp)
{
    return (force_convention == LRT_FORCE_PAPER_LITERAL) ? -f_imp : f_imp;
}

int32_t lrt_within_bounds(double v, double lo, int32_t lo_closed, double hi, int32_t hi_closed)
{
    const bool above = (lo_closed != 0) ? (v >= lo) : (v > lo);
    const bool below = (hi_closed != 0) ? (v <= hi) : (v < hi);
    return (above && below) ? 1 : 0;
}

int32_t lrt_controller_check(const lrt_controller *ctl)
{
    int i;

    /* Every field against the schema's bounds, in the order of LRT_CONTROLLER_BOUNDS. */
#define LRT_CHECK_CONTROLLER_BOUND(field, code, lo, lo_closed, hi, hi_closed) \
    if (lrt_within_bounds(ctl->field, (lo), (lo_closed), (hi), (hi_closed)) == 0) { \
        return (code); \
    }
    LRT_CONTROLLER_BOUNDS(LRT_CHECK_CONTROLLER_BOUND)

    /* The rules between fields (the schema's model validators). */
    for (i = 0; i < 2; ++i) {
        if (!(ctl->joint_min[i] < ctl->joint_max[i])) return LRT_CONFIG_BAD_JOINT_LIMIT;
    }
    for (i = 0; i < 2; ++i) {
        if (!(ctl->q_ref[i] >= ctl->joint_min[i] && ctl->q_ref[i] <= ctl->joint_max[i])) {
            return LRT_CONFIG_BAD_REFERENCE;
        }
    }
    if (ctl->force_convention != LRT_FORCE_PAPER_LITERAL
        && ctl->force_convention != LRT_FORCE_COMPRESS_UNDER_LOAD) {
        return LRT_CONFIG_BAD_FORCE_CONVENTION;
    }
    return LRT_CONFIG_OK;
}

static void zero_output(lrt_impedance_output *out, uint32_t status)
{
    int i;
    for (i = 0; i < 2; ++i) {
        out->tau[i] = 0.0;
        out->tau_demand[i] = 0.0;
        out->qdd_desired[i] = 0.0;
    }
    out->status = status;
}

/* Eq. (13): the desired joint accelerations q''_d = A^-1 rhs, A = diag(m_fx, m_fy) a.
 * Returns LRT_STATUS_NEAR_SINGULAR where the knee guard held the determinant. */
static uint32_t desired_joint_acceleration(const lrt_controller *ctl, const lrt_foot_kinematics *fk,
                                           double f_imp, double sin_q2, double qdd[2])
{
    const lrt_impedance_gains *g = &ctl->gains;
    const double a[4] = {g->m_fx * fk->a[0], g->m_fx * fk->a[1], g->m_fy * fk->a[2], g->m_fy * fk->a[3]};
    const double rhs[2] = {
        -g->b_fx * fk->dx_rel - g->k_fx * fk->x_rel - g->m_fx * fk->n[0],
        lrt_filter_drive_force(ctl->force_convention, f_imp) - g->b_fy * fk->dy_rel - g->k_fy * fk->y_rel
            - g->m_fy * fk->n[1]};
    uint32_t status = LRT_STATUS_OK;
    double det;

    /* det A = -m_fx m_fy l1 l2 sin q2 (docs/model.md §6). Near the straight or
     * folded knee the determinant is held at the guard threshold, keeping the
     * sign of sin q2 (+ at exactly zero), so q''_d stays bounded. */
    if (fabs(sin_q2) < ctl->singular_sin_min) {
        const double held = (sin_q2 < 0.0) ? -ctl->singular_sin_min : ctl->singular_sin_min;
        det = -g->m_fx * g->m_fy * ctl->leg.length_1 * ctl->leg.length_2 * held;
        status = LRT_STATUS_NEAR_SINGULAR;
    } else {
        det = a[0] * a[3] - a[1] * a[2];
    }
    qdd[0] = (a[3] * rhs[0] - a[1] * rhs[1]) / det;
    qdd[1] = (a[0] * rhs[1] - a[2] * rhs[0]) / det;
    return status;
}

/* Eq. (14): tau_d = -J_g^T f_ex + M_g q''_d + C_g. */
static void joint_torque_demand(const lrt_generalized_dynamics *gd, const lrt_foot_force *force,
                                const double qdd[2], double tau_demand[2])
{
    int i;
    for (i = 0; i < 2; ++i) {
        tau_demand[i] = -(gd->jacobian_t[2 * i] * force->f_imp + gd->jacobian_t[2 * i + 1] * force->f_f)
                        + gd->mass[2 * i] * qdd[0] + gd->mass[2 * i + 1] * qdd[1] + gd->bias[i];
    }
}

/* The command: each demand clamped to its torque limit. Returns TORQUE_SATURATED if one was. */
static uint32_t saturate(const double limit[2], const double tau_demand[2], double tau[2])
{
    uint32_t status = LRT_STATUS_OK;
    int i;
    for (i = 0; i < 2; ++i) {
        tau[i] = tau_demand[i];
        if (tau[i] > limit[i]) {
            tau[i] = limit[i];
            status = LRT_STATUS_TORQUE_SATURATED;
        } else if (tau[i] < -limit[i]) {
            tau[i] = -limit[i];
            status = LRT_STATUS_TORQUE_SATURATED;
        } else {
            /* inside its limit: the demand */
        }
    }
    return status;
}

uint32_t lrt_impedance_torque(const lrt_controller *ctl,
                              const lrt_joint_state *state,
                              const lrt_foot_force *force,
                              lrt_impedance_output *out)
{
    const double q[3] = {0.0, state->q[0], state->q[1]};
    lrt_leg_trig t;
    lrt_leg_trig_eval(q, &t);
    return lrt_impedance_torque_at(ctl, &t, state, force, out);
}

uint32_t lrt_impedance_torque_at(const lrt_controller *ctl, const lrt_leg_trig *trig,
                                 const lrt_joint_state *state,
                                 const lrt_foot_force *force,
                                 lrt_impedance_output *out)
{
    lrt_foot_kinematics fk;
    lrt_generalized_dynamics gd;
    double sin_q2;
    uint32_t status = LRT_STATUS_OK;
    int i;

    if (!(isfinite(state->q[0]) && isfinite(state->q[1]) && isfinite(state->dq[0])
          && isfinite(state->dq[1]) && isfinite(force->f_imp) && isfinite(force->f_f))) {
        zero_output(out, LRT_STATUS_NONFINITE_INPUT);
        return out->status;
    }
    for (i = 0; i < 2; ++i) {
        if (state->q[i] < ctl->joint_min[i] || state->q[i] > ctl->joint_max[i]) {
            status |= LRT_STATUS_JOINT_LIMIT;
        }
    }

    lrt_law_terms_at(&ctl->leg, ctl->q_ref, trig, state, &fk, &gd, &sin_q2);  /* Eqs. (10)-(12), Eq. (6) */
    status |= desired_joint_acceleration(ctl, &fk, force->f_imp, sin_q2, out->qdd_desired);
    joint_torque_demand(&gd, force, out->qdd_desired, out->tau_demand);
    if (!(isfinite(out->tau_demand[0]) && isfinite(out->tau_demand[1])
          && isfinite(out->qdd_desired[0]) && isfinite(out->qdd_desired[1]))) {
        zero_output(out, status | LRT_STATUS_NONFINITE_OUTPUT);
        return out->status;
    }
    status |= saturate(ctl->torque_limit, out->tau_demand, out->tau);
    out->status = status;
    return status;
}

uint32_t lrt_crc32(uint32_t crc, const uint8_t *data, size_t len)
{
    uint32_t c = ~crc;
    size_t i;
    int bit;
    for (i = 0; i < len; ++i) {
        c ^= data[i];
        for (bit = 0; bit < 8; ++bit) {
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
        }
    }
    return ~c;
}

uint32_t lrt_crc32_double(uint32_t crc, double d)
{
    union { double d; uint64_t u; } pun;
    uint8_t le[sizeof(double)];
    size_t b;
    pun.d = d;
    for (b = 0; b < sizeof(double); ++b) {
        le[b] = (uint8_t)(pun.u >> (8u * b));
    }
    return lrt_crc32(crc, le, sizeof le);
}

uint32_t lrt_crc32_gains(uint32_t crc, const lrt_impedance_gains *gains)
{
    /* The struct's object representation, a double at a time (reading any object as
     * unsigned char is defined in C99). */
    const unsigned char *bytes = (const unsigned char *)gains;
    uint32_t c = crc;
    size_t at;
    size_t b;
    for (at = 0; at < sizeof *gains; at += sizeof(double)) {
        union { double d; unsigned char c[sizeof(double)]; } pun;
        for (b = 0; b < sizeof(double); ++b) {
            pun.c[b] = bytes[at + b];
        }
        c = lrt_crc32_double(c, pun.d);
    }
    return c;
}

uint32_t lrt_gains_crc32(const lrt_impedance_gains *gains)
{
    return lrt_crc32_gains(0u, gains);
}

uint32_t lrt_controller_crc32(const lrt_controller *ctl)
{
    const lrt_leg_params *l = &ctl->leg;
    const double fields[18] = {
        l->body_mass, l->mass_1, l->length_1, l->inertia_1, l->mass_2, l->length_2, l->inertia_2, l->gravity,
        ctl->q_ref[0], ctl->q_ref[1], ctl->torque_limit[0], ctl->torque_limit[1],
        ctl->joint_min[0], ctl->joint_min[1], ctl->joint_max[0], ctl->joint_max[1],
        ctl->singular_sin_min, (double)ctl->force_convention
    };
    uint32_t crc = 0u;
    size_t i;
    for (i = 0; i < (sizeof(fields) / sizeof(fields[0])); ++i) {
        crc = lrt_crc32_double(crc, fields[i]);
    }
    return crc;
}
