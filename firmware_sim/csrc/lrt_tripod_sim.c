/*
 * lrt_tripod_sim.c -- the tripod's lockstep tick loop and its landing metrics (lrt_tripod_sim.h).
 */
#include "lrt_tripod_sim.h"

#include <math.h>

#define LEG_COLUMN(i, c) (LRT_TRIPOD_LOG_LEG0 + (i) * LRT_TRIPOD_LEG_COLUMNS + (c))

int32_t lrt_inside_triangle(const double point[2], const double corners[6])
{
    double side[3];
    int i;
    for (i = 0; i < 3; ++i) {
        const double *a = &corners[2 * i], *b = &corners[2 * ((i + 1) % 3)];
        side[i] = (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]);
    }
    return (side[0] >= 0.0 && side[1] >= 0.0 && side[2] >= 0.0) || (side[0] <= 0.0 && side[1] <= 0.0 && side[2] <= 0.0);
}

void lrt_tripod_metrics_reset(lrt_tripod_metrics *m)
{
    int i, j;
    m->touched = 0;
    m->first_leg = -1;
    m->touchdown_time = m->touchdown_com_height = m->touchdown_com_velocity = NAN;
    m->max_com_rise = 0.0;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        m->foot_touched[i] = 0;
        m->foot_touchdown_time[i] = NAN;
        m->max_foot_lift[i] = -INFINITY;
        m->liftoffs[i] = 0;
        m->peak_f_imp[i] = 0.0;
        m->peak_f_imp_time[i] = NAN;
        m->min_f_imp[i] = 0.0;
        m->max_slip[i] = 0.0;
        for (j = 0; j < 3; ++j) m->touchdown_foot[i][j] = NAN;
    }
    for (i = 0; i < 2 * LRT_TRIPOD_LEGS; ++i) {
        m->peak_torque[i] = 0.0;
        m->peak_torque_time[i] = NAN;
    }
    m->feet_down = 0;
    m->airborne_after_touchdown = 0;
    m->flights = 0;
    m->max_airborne_com_velocity = -INFINITY;
    m->max_airborne_com_velocity_time = NAN;
    m->max_tilt = 0.0;
    m->max_tilt_time = NAN;
    m->outside_time = m->max_outside_time = 0.0;
    m->tip_over_time = NAN;
    m->tip_over_rule = 0;
    m->last_unsettled_time = NAN;
    m->body_strike_time = NAN;
    m->peak_body_force = 0.0;
    m->activation_time = m->degraded_time = m->first_fault_time = NAN;
    m->first_fault_leg = -1;
    m->first_fault = 0;
    m->status_union = 0;
    m->saturated_ticks = 0;
}

void lrt_tripod_metrics_update(const lrt_tripod_sim_config *cfg, lrt_tripod_metrics *m, const double row[])
{
    const double t = row[LRT_TRIPOD_LOG_T], dt = cfg->plant.tick_s;
    const double com_height = row[LRT_TRIPOD_LOG_COM_Y], v_up = row[LRT_TRIPOD_LOG_COM_VY];
    const double speed = sqrt(row[LRT_TRIPOD_LOG_COM_VX] * row[LRT_TRIPOD_LOG_COM_VX] + v_up * v_up
                              + row[LRT_TRIPOD_LOG_COM_VZ] * row[LRT_TRIPOD_LOG_COM_VZ]);
    const double rate = sqrt(row[LRT_TRIPOD_LOG_RATE_X] * row[LRT_TRIPOD_LOG_RATE_X]
                             + row[LRT_TRIPOD_LOG_RATE_Y] * row[LRT_TRIPOD_LOG_RATE_Y]
                             + row[LRT_TRIPOD_LOG_RATE_Z] * row[LRT_TRIPOD_LOG_RATE_Z]);
    double corners[6], point[2];
    int i, down = 0, saturated = 0;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        const double lift = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_LIFT)];
        const int foot_down = lift < 0.0;
        const double x = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_X)], z = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_Z)];
        const double f = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_F_IMP)];
        const uint32_t status = (uint32_t)row[LEG_COLUMN(i, LRT_TRIPOD_LEG_STATUS)];
        int j;
        corners[2 * i] = x;
        corners[2 * i + 1] = z;
        down += foot_down;
        if (foot_down && !m->foot_touched[i]) {
            m->foot_touched[i] = 1;
            m->foot_touchdown_time[i] = t;
            m->touchdown_foot[i][0] = x;
            m->touchdown_foot[i][1] = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_Y)];
            m->touchdown_foot[i][2] = z;
            if (!m->touched) {
                m->touched = 1;
                m->first_leg = i;
                m->touchdown_time = t;
                m->touchdown_com_height = com_height;
                if (t <= 0.0) m->touchdown_com_velocity = v_up; /* released in the ground: no tick before */
            }
        }
        if (m->foot_touched[i]) {
            const double dx = x - m->touchdown_foot[i][0], dz = z - m->touchdown_foot[i][2];
            const double slip = sqrt(dx * dx + dz * dz);
            if (lift > m->max_foot_lift[i]) m->max_foot_lift[i] = lift;
            if (slip > m->max_slip[i]) m->max_slip[i] = slip;
        }
        if (f > m->peak_f_imp[i]) {
            m->peak_f_imp[i] = f;
            m->peak_f_imp_time[i] = t;
        }
        if (f < m->min_f_imp[i]) m->min_f_imp[i] = f;
        for (j = 0; j < 2; ++j) {
            const double tau = fabs(row[LEG_COLUMN(i, LRT_TRIPOD_LEG_TAU_HIP + j)]);
            if (tau > m->peak_torque[2 * i + j]) {
                m->peak_torque[2 * i + j] = tau;
                m->peak_torque_time[2 * i + j] = t;
            }
        }
        m->status_union |= status;
        if (status & LRT_STATUS_TORQUE_SATURATED) saturated = 1;
        if (isnan(m->first_fault_time) && row[LEG_COLUMN(i, LRT_TRIPOD_LEG_LIFECYCLE)] == (double)LRT_LIFECYCLE_FAULT) {
            m->first_fault_time = t;
            m->first_fault_leg = i;
            m->first_fault = (int32_t)row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FAULT)];
        }
    }
    /* Liftoffs: a foot that was down at the last tick and is not now (after its touchdown). */
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        const int was_down = (m->feet_down >> i) & 1;
        const int now_down = row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_LIFT)] < 0.0;
        if (was_down && !now_down) ++m->liftoffs[i];
    }
    m->feet_down = 0;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        if (row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_LIFT)] < 0.0) m->feet_down |= 1 << i;
    }
    if (!m->touched) m->touchdown_com_velocity = v_up; /* the last tick before contact */
    if (m->touched) {
        const double rise = com_height - m->touchdown_com_height;
        /* In flight: no foot and not the body on the ground (then the whole CoM is ballistic). */
        const int airborne = down == 0 && !(row[LRT_TRIPOD_LOG_BODY_FORCE] > 0.0);
        if (rise > m->max_com_rise) m->max_com_rise = rise;
        if (airborne && !m->airborne_after_touchdown) ++m->flights;
        m->airborne_after_touchdown = airborne;
        if (airborne && v_up > m->max_airborne_com_velocity) {
            m->max_airborne_com_velocity = v_up;
            m->max_airborne_com_velocity_time = t;
        }
    }
    if (row[LRT_TRIPOD_LOG_TILT] > m->max_tilt) {
        m->max_tilt = row[LRT_TRIPOD_LOG_TILT];
        m->max_tilt_time = t;
    }
    point[0] = row[LRT_TRIPOD_LOG_COM_X];
    point[1] = row[LRT_TRIPOD_LOG_COM_Z];
    if (lrt_inside_triangle(point, corners)) {
        m->outside_time = 0.0;
    } else if (down > 0) {
        m->outside_time += dt;
        if (m->outside_time > m->max_outside_time) m->max_outside_time = m->outside_time;
    }
    if (m->tip_over_rule == 0 && m->touched) { /* a release tilted beyond the angle is not yet a tip-over */
        if (row[LRT_TRIPOD_LOG_TILT] > cfg->tip_angle) m->tip_over_rule = 1;
        else if (m->outside_time > cfg->tip_time) m->tip_over_rule = 2;
        if (m->tip_over_rule != 0) m->tip_over_time = t;
    }
    if (!(m->touched && down == LRT_TRIPOD_LEGS && speed < cfg->settle_speed && rate < cfg->settle_rate)) {
        m->last_unsettled_time = t;
    }
    if (row[LRT_TRIPOD_LOG_BODY_FORCE] > 0.0 && isnan(m->body_strike_time)) m->body_strike_time = t;
    if (row[LRT_TRIPOD_LOG_BODY_FORCE] > m->peak_body_force) m->peak_body_force = row[LRT_TRIPOD_LOG_BODY_FORCE];
    if (isnan(m->activation_time) && row[LRT_TRIPOD_LOG_LIFECYCLE] == (double)LRT_LIFECYCLE_ACTIVE) m->activation_time = t;
    if (isnan(m->degraded_time) && row[LRT_TRIPOD_LOG_LIFECYCLE] == (double)LRT_LIFECYCLE_DEGRADED) m->degraded_time = t;
    if (saturated) ++m->saturated_ticks;
}

void lrt_tripod_sim_init(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, const double position[3],
                         const double attitude[4], const double world_velocity[3], const double rate[3],
                         const double q[6])
{
    int i, k;
    lrt_tripod_init(&st->plant, position, attitude, world_velocity, rate, q);
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        lrt_sensors_init(&cfg->sensors[i], &st->sensors[i]);
        for (k = 0; k < 6; ++k) st->held[i][k] = 0.0;
        for (k = 0; k < LRT_INPUT_KINDS; ++k) st->last_valid[i][k] = -1;
    }
    lrt_tripod_lifecycle_init(&st->lifecycle, 0);
    lrt_tripod_metrics_reset(&st->metrics);
    lrt_sim_nav_init(&cfg->navigation, &st->nav, &cfg->controller, &st->active);
    for (k = 0; k < LRT_TRIPOD_LOG_COLUMNS; ++k) st->last_row[k] = NAN;
    st->tick = 0;
    st->stop_reason = LRT_STOP_NONE;
}

/* The body axis (the attitude's second column) from the ground normal, rad. */
static double tilt_from_normal(const double qt[4], const double n[3])
{
    const double w = qt[0], x = qt[1], y = qt[2], z = qt[3];
    const double axis[3] = {2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)};
    double c = axis[0] * n[0] + axis[1] * n[1] + axis[2] * n[2];
    c = c > 1.0 ? 1.0 : (c < -1.0 ? -1.0 : c);
    return acos(c);
}

/* The early verdict after this tick's metrics, or LRT_STOP_NONE. */
static int32_t early_verdict(const lrt_tripod_sim_config *cfg, const lrt_tripod_metrics *m, int32_t flights_before,
                             const double row[])
{
    if (m->flights > flights_before) {
        const double g = cfg->plant.leg.gravity;
        const double h = isnan(cfg->fall_height) ? cfg->release_height - m->touchdown_com_height : cfg->fall_height;
        const double v_esc = isnan(cfg->escape_velocity) ? sqrt(2.0 * g * (h > 0.0 ? h : 0.0)) : cfg->escape_velocity;
        if (row[LRT_TRIPOD_LOG_COM_VY] > v_esc) return LRT_STOP_ESCAPE;
    }
    if (m->tip_over_rule != 0) return LRT_TRIPOD_STOP_TIP_OVER;
    if (m->touched && !isnan(m->last_unsettled_time) && row[LRT_TRIPOD_LOG_T] - m->last_unsettled_time >= cfg->settle_hold_s) {
        return LRT_STOP_SETTLED;
    }
    return LRT_STOP_NONE;
}

static void log_row(const lrt_tripod_sim_config *cfg, const lrt_tripod_sim_state *st, const lrt_tripod_foot feet[3],
                    const double tau[6], const uint32_t status[3], const int32_t lifecycle[7], double t, double row[])
{
    const lrt_tripod_state *s = &st->plant;
    double com[3], com_v[3];
    int i, n;
    lrt_tripod_com(&cfg->plant, s, com, com_v);
    row[LRT_TRIPOD_LOG_T] = t;
    for (n = 0; n < 3; ++n) {
        row[LRT_TRIPOD_LOG_BODY_X + n] = s->position[n];
        row[LRT_TRIPOD_LOG_RATE_X + n] = s->rate[n];
        row[LRT_TRIPOD_LOG_COM_X + n] = com[n];
        row[LRT_TRIPOD_LOG_COM_VX + n] = com_v[n];
    }
    for (n = 0; n < 4; ++n) row[LRT_TRIPOD_LOG_QW + n] = s->attitude[n];
    row[LRT_TRIPOD_LOG_TILT] = tilt_from_normal(s->attitude, cfg->plant.ground_normal);
    row[LRT_TRIPOD_LOG_LIFECYCLE] = (double)lifecycle[0];
    {
        double body_force[3];
        lrt_tripod_body_contact(&cfg->plant, s, body_force, &row[LRT_TRIPOD_LOG_BODY_FORCE],
                                &row[LRT_TRIPOD_LOG_BODY_LOWEST]);
    }
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_Q1)] = s->q[2 * i];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_Q2)] = s->q[2 * i + 1];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_DQ1)] = s->dq[2 * i];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_DQ2)] = s->dq[2 * i + 1];
        for (n = 0; n < 3; ++n) row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_X + n)] = feet[i].position[n];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FOOT_LIFT)] = -feet[i].penetration;
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_F_IMP)] = feet[i].leg_frame_force[1];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_F_F)] = feet[i].leg_frame_force[0];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_F_OUT)] = feet[i].leg_frame_force[2];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_TAU_HIP)] = tau[2 * i];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_TAU_KNEE)] = tau[2 * i + 1];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_STATUS)] = (double)status[i];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_LIFECYCLE)] = (double)lifecycle[1 + 2 * i];
        row[LEG_COLUMN(i, LRT_TRIPOD_LEG_FAULT)] = (double)lifecycle[2 + 2 * i];
    }
}

/* The controller's tick over three legs: each leg's sensors sampled and held; the gain schedule's
 * step (navigation.enabled: one lander-wide selection on the largest held normal force, as the node
 * selects; the estimate of the whole CoM's vertical velocity, computed only on a sampling tick); each
 * leg's law; the lander's lifecycle; the commands quantized. status[i]: leg i's law status while its
 * torque is commanded. */
static void controller_tick(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, const lrt_tripod_foot feet[3],
                            double tau[6], uint32_t status[3])
{
    lrt_supervisor_input in[LRT_TRIPOD_LEGS];
    double tau_law[6], tau_out[6];
    int i;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        const lrt_tripod_state *s = &st->plant;
        const double truth[6] = {s->q[2 * i], s->q[2 * i + 1], s->dq[2 * i], s->dq[2 * i + 1],
                                 feet[i].leg_frame_force[1], feet[i].leg_frame_force[0]};
        double meas[6];
        lrt_sensors_sample(&cfg->sensors[i], &st->sensors[i], truth, meas);
        lrt_sim_hold_inputs(&cfg->sensors[i], st->tick, meas, st->held[i], st->last_valid[i]);
    }
    if (cfg->navigation.enabled) {
        double f_normal = -INFINITY, com[3], com_v[3] = {0.0, 0.0, 0.0};
        int32_t band;
        for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
            if (st->held[i][4] > f_normal) f_normal = st->held[i][4];
        }
        if (lrt_sim_nav_samples(&cfg->navigation, st->tick)) {
            lrt_tripod_com(&cfg->plant, &st->plant, com, com_v);  /* the lander's descent: its whole CoM's */
        }
        band = lrt_sim_nav_step(&cfg->navigation, &st->nav, st->tick, cfg->plant.tick_s, com_v[1], f_normal);
        st->active.gains = cfg->navigation.schedule.gains[band];
    }
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        lrt_sim_leg_law(&st->active, st->tick, st->held[i], st->last_valid[i], &in[i], &tau_law[2 * i]);
        in[i].peer_alive = 1;
        in[i].requests = 0u;
    }
    lrt_tripod_lifecycle_step(&cfg->lifecycle, &cfg->supervisor, &st->active, &st->lifecycle, in,
                              st->tick == cfg->arm_tick ? (uint32_t)LRT_REQUEST_ARM : 0u, tau_law, tau_out);
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        const int commanded = st->lifecycle.leg[i].lifecycle == LRT_LIFECYCLE_ACTIVE && !st->lifecycle.all_latched;
        status[i] = commanded ? in[i].status : 0u;
    }
    for (i = 0; i < 2 * LRT_TRIPOD_LEGS; ++i) tau[i] = lrt_quantize(tau_out[i], cfg->torque_resolution);
}

/* The lander's lifecycle, then each leg's lifecycle and fault, as log_row takes them. */
static void lifecycle_of(const lrt_tripod_lifecycle_state *l, int32_t out[7])
{
    int i;
    out[0] = l->lifecycle;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        out[1 + 2 * i] = l->leg[i].lifecycle;
        out[2 + 2 * i] = l->leg[i].fault;
    }
}

void lrt_tripod_sim_sense(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st,
                          double meas[LRT_TRIPOD_LEGS][6])
{
    const lrt_tripod_state *s = &st->plant;
    lrt_tripod_foot feet[3];
    int i;
    lrt_tripod_feet(&cfg->plant, s, feet);
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        const double truth[6] = {s->q[2 * i], s->q[2 * i + 1], s->dq[2 * i], s->dq[2 * i + 1],
                                 feet[i].leg_frame_force[1], feet[i].leg_frame_force[0]};
        lrt_sensors_sample(&cfg->sensors[i], &st->sensors[i], truth, meas[i]);
    }
}

int32_t lrt_tripod_sim_apply(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, const double tau[6],
                             const uint32_t status[3], const int32_t lifecycle[7], double row[])
{
    lrt_tripod_foot feet[3];
    int c;
    lrt_tripod_feet(&cfg->plant, &st->plant, feet);
    log_row(cfg, st, feet, tau, status, lifecycle, (double)st->tick * cfg->plant.tick_s, row);
    if (row != st->last_row) {
        for (c = 0; c < LRT_TRIPOD_LOG_COLUMNS; ++c) st->last_row[c] = row[c];
    }
    lrt_tripod_metrics_update(cfg, &st->metrics, row);
    lrt_tripod_advance(&cfg->plant, &st->plant, tau);
    ++st->tick;
    if (!lrt_tripod_state_valid(&st->plant)) {
        st->stop_reason = LRT_STOP_DIVERGED;
        return 0;
    }
    return 1;
}

int64_t lrt_tripod_sim_run(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, int64_t n_ticks, double *log)
{
    int64_t k;
    if (st->stop_reason != LRT_STOP_NONE) return 0;
    for (k = 0; k < n_ticks; ++k) {
        double *row = log != NULL ? log + k * LRT_TRIPOD_LOG_COLUMNS : st->last_row;
        lrt_tripod_foot feet[3];
        double tau[6];
        uint32_t status[3];
        const double t = (double)st->tick * cfg->plant.tick_s;
        const int32_t flights_before = st->metrics.flights;
        int c;

        lrt_tripod_feet(&cfg->plant, &st->plant, feet);
        int32_t lifecycle[7];
        controller_tick(cfg, st, feet, tau, status);
        lifecycle_of(&st->lifecycle, lifecycle);
        log_row(cfg, st, feet, tau, status, lifecycle, t, row);
        if (row != st->last_row) {
            for (c = 0; c < LRT_TRIPOD_LOG_COLUMNS; ++c) st->last_row[c] = row[c];
        }
        lrt_tripod_metrics_update(cfg, &st->metrics, row);
        if (cfg->early_verdict) {
            st->stop_reason = early_verdict(cfg, &st->metrics, flights_before, row);
            if (st->stop_reason != LRT_STOP_NONE) {
                ++st->tick;
                return k + 1;
            }
        }
        lrt_tripod_advance(&cfg->plant, &st->plant, tau);
        ++st->tick;
        if (!lrt_tripod_state_valid(&st->plant)) {
            st->stop_reason = LRT_STOP_DIVERGED;
            return k + 1;
        }
    }
    return n_ticks;
}
