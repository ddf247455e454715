/*
 * lrt_sim.c -- sensors, the lockstep tick loop, landing metrics.
 */
#include "lrt_sim.h"

#include <math.h>

double lrt_quantize(double x, double resolution)
{
    return resolution > 0.0 ? resolution * nearbyint(x / resolution) : x;
}

/* xorshift64* (Vigna): small, good enough for sensor noise, seedable. */
static uint64_t next_u64(uint64_t *state)
{
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return x * 0x2545F4914F6CDD1DULL;
}

static double gaussian(uint64_t *state)
{
    /* Box-Muller; u1 in (0, 1]. */
    const double u1 = ((double)(next_u64(state) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
    const double u2 = (double)(next_u64(state) >> 11) * (1.0 / 9007199254740992.0);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

void lrt_sensors_init(const lrt_sensor_params *p, lrt_sensor_state *s)
{
    int i, j;
    for (i = 0; i <= LRT_SENSOR_MAX_DELAY; ++i) {
        for (j = 0; j < 6; ++j) s->history[i][j] = 0.0;
    }
    s->next = 0;
    s->count = 0;
    s->rng = p->seed ^ 0x9E3779B97F4A7C15ULL;
    if (s->rng == 0) s->rng = 1; /* xorshift must not start at zero */
}

void lrt_sensors_sample(const lrt_sensor_params *p, lrt_sensor_state *s, const double truth[6],
                        double measured[6])
{
    const int32_t size = LRT_SENSOR_MAX_DELAY + 1;
    double *slot = s->history[s->next];
    int32_t delay = p->delay_ticks, back;
    int i;
    slot[0] = lrt_quantize(truth[0], p->angle_resolution);
    slot[1] = lrt_quantize(truth[1], p->angle_resolution);
    slot[2] = lrt_quantize(truth[2], p->rate_resolution);
    slot[3] = lrt_quantize(truth[3], p->rate_resolution);
    slot[4] = truth[4] + p->normal_bias + (p->normal_noise_std > 0.0 ? p->normal_noise_std * gaussian(&s->rng) : 0.0);
    slot[5] = truth[5] + p->friction_bias
              + (p->friction_noise_std > 0.0 ? p->friction_noise_std * gaussian(&s->rng) : 0.0);
    slot[4] = lrt_quantize(slot[4], p->force_resolution);
    slot[5] = lrt_quantize(slot[5], p->force_resolution);
    if (s->count < size) ++s->count;
    /* Before delay_ticks samples exist, the oldest one is delivered. */
    if (delay > s->count - 1) delay = s->count - 1;
    back = (s->next - delay + size) % size;
    for (i = 0; i < 6; ++i) measured[i] = s->history[back][i];
    s->next = (s->next + 1) % size;
}

void lrt_sim_metrics_reset(lrt_sim_metrics *m)
{
    int i;
    m->touched = 0;
    m->touchdown_time = m->touchdown_tick_time = NAN;
    m->touchdown_body_height = m->touchdown_body_velocity = NAN;
    m->touchdown_foot_x = NAN;
    m->max_foot_lift = m->max_body_rise = m->max_slip = 0.0;
    m->peak_torque[0] = m->peak_torque[1] = 0.0;
    m->peak_torque_time[0] = m->peak_torque_time[1] = NAN;
    m->peak_f_imp = 0.0;
    m->peak_f_imp_time = NAN;
    m->min_f_imp = 0.0;
    m->liftoffs = 0;
    m->airborne = 0;
    m->first_liftoff_time = m->last_touchdown_time = NAN;
    m->max_airborne_com_velocity = -INFINITY;
    m->max_airborne_com_velocity_time = NAN;
    m->last_unsettled_time = NAN;
    m->activation_time = m->first_fault_time = NAN;
    m->first_fault = 0;
    m->status_union = 0;
    m->saturated_ticks = 0;
    for (i = 0; i < LRT_LOG_COLUMNS; ++i) m->previous[i] = NAN;
}

void lrt_sim_init(const lrt_sim_config *cfg, lrt_sim_state *st, double y_b, double dy_b,
                  const double q_joint[2])
{
    int i;
    lrt_plant_init(&st->plant, y_b, dy_b, q_joint);
    lrt_sensors_init(&cfg->sensors, &st->sensors);
    lrt_supervisor_init(&st->supervisor, 0);
    for (i = 0; i < 6; ++i) st->held[i] = 0.0;
    for (i = 0; i < LRT_INPUT_KINDS; ++i) st->last_valid[i] = -1;
    lrt_sim_nav_init(&cfg->navigation, &st->nav, &cfg->controller, &st->active);
    st->tick = 0;
    st->stop_reason = LRT_STOP_NONE;
    st->predicted_rise = NAN;
    lrt_sim_metrics_reset(&st->metrics);
}

/* The early verdict after this tick's metrics, or LRT_STOP_NONE. */
static int32_t early_verdict(const lrt_sim_config *cfg, lrt_sim_state *st, int32_t liftoffs_before,
                             const double row[])
{
    const lrt_sim_metrics *m = &st->metrics;
    if (m->liftoffs > liftoffs_before) {
        const double g = cfg->plant.leg.gravity;
        const double v = row[LRT_LOG_COM_VELOCITY];
        const double h = isnan(cfg->fall_height) ? cfg->release_height - m->touchdown_body_height
                                                 : cfg->fall_height;
        const double v_esc = isnan(cfg->escape_velocity) ? sqrt(2.0 * g * (h > 0.0 ? h : 0.0))
                                                         : cfg->escape_velocity;
        st->predicted_rise = (g > 0.0 && v > 0.0) ? v * v / (2.0 * g) : (v > 0.0 ? INFINITY : 0.0);
        if (v > v_esc) return LRT_STOP_ESCAPE;
    }
    /* Airborne after a liftoff below the escape velocity, this flight is ballistic and cannot
     * escape: once a threshold is passed the verdict is bounce. (On the ground a threshold
     * can be passed by the leg extending, and a later liftoff may still escape.) */
    if (m->airborne && (m->max_foot_lift > cfg->max_foot_lift || m->max_body_rise > cfg->max_body_rise)) {
        return LRT_STOP_BOUNCE;
    }
    if (m->touched && row[LRT_LOG_Y_F] < 0.0 && fabs(row[LRT_LOG_DY_B]) < cfg->settle_speed
        && row[LRT_LOG_T] - m->last_unsettled_time >= cfg->settle_hold_s) {
        return LRT_STOP_SETTLED;
    }
    return LRT_STOP_NONE;
}

void lrt_sim_metrics_update(lrt_sim_metrics *m, double settle_speed, const double row[])
{
    const double t = row[LRT_LOG_T];
    const uint32_t status = (uint32_t)row[LRT_LOG_STATUS];
    const double y_f = row[LRT_LOG_Y_F];
    const int down = y_f < 0.0;
    int i;
    if (!m->touched) {
        if (down) {
            const double *prev = m->previous;
            const int first = t <= 0.0; /* released in the ground: no sample before */
            const double w = first ? 1.0 : prev[LRT_LOG_Y_F] / (prev[LRT_LOG_Y_F] - y_f);
            m->touched = 1;
            m->touchdown_tick_time = m->last_touchdown_time = t;
            m->touchdown_time = first ? t : prev[LRT_LOG_T] + w * (t - prev[LRT_LOG_T]);
            m->touchdown_body_height = first ? row[LRT_LOG_Y_B]
                                             : prev[LRT_LOG_Y_B] + w * (row[LRT_LOG_Y_B] - prev[LRT_LOG_Y_B]);
            m->touchdown_body_velocity = first ? row[LRT_LOG_DY_B] : prev[LRT_LOG_DY_B];
            m->touchdown_foot_x = row[LRT_LOG_X_F];
        }
    } else if (m->airborne && down) {
        m->airborne = 0;
        m->last_touchdown_time = t;
    } else if (!m->airborne && !down) {
        m->airborne = 1;
        ++m->liftoffs;
        if (m->liftoffs == 1) m->first_liftoff_time = t;
    }
    if (m->touched) {
        const double rise = row[LRT_LOG_Y_B] - m->touchdown_body_height;
        const double slip = fabs(row[LRT_LOG_X_F] - m->touchdown_foot_x);
        if (y_f > m->max_foot_lift) m->max_foot_lift = y_f;
        if (rise > m->max_body_rise) m->max_body_rise = rise;
        if (slip > m->max_slip) m->max_slip = slip;
        if (m->airborne) {
            const double v = row[LRT_LOG_COM_VELOCITY];
            if (v > m->max_airborne_com_velocity) {
                m->max_airborne_com_velocity = v;
                m->max_airborne_com_velocity_time = t;
            }
        }
    }
    if (!(m->touched && down && fabs(row[LRT_LOG_DY_B]) < settle_speed)) m->last_unsettled_time = t;
    for (i = 0; i < 2; ++i) {
        const double tau = fabs(row[LRT_LOG_TAU_HIP + i]);
        if (tau > m->peak_torque[i]) {
            m->peak_torque[i] = tau;
            m->peak_torque_time[i] = t;
        }
    }
    if (row[LRT_LOG_F_IMP] > m->peak_f_imp) {
        m->peak_f_imp = row[LRT_LOG_F_IMP];
        m->peak_f_imp_time = t;
    }
    if (row[LRT_LOG_F_IMP] < m->min_f_imp) m->min_f_imp = row[LRT_LOG_F_IMP];
    if (isnan(m->activation_time) && row[LRT_LOG_LIFECYCLE] == (double)LRT_LIFECYCLE_ACTIVE) m->activation_time = t;
    if (isnan(m->first_fault_time) && row[LRT_LOG_LIFECYCLE] == (double)LRT_LIFECYCLE_FAULT) {
        m->first_fault_time = t;
        m->first_fault = (int32_t)row[LRT_LOG_FAULT];
    }
    m->status_union |= status;
    if (status & LRT_STATUS_TORQUE_SATURATED) ++m->saturated_ticks;
    for (i = 0; i < LRT_LOG_COLUMNS; ++i) m->previous[i] = row[i];
}

static void log_row_at(const lrt_plant_state *s, const double foot[2], double com_velocity, const lrt_foot_force *f,
                       const double tau[2], uint32_t status, int32_t lifecycle, int32_t fault, double t, double row[])
{
    row[LRT_LOG_T] = t;
    row[LRT_LOG_Y_B] = s->q[0];
    row[LRT_LOG_Q1] = s->q[1];
    row[LRT_LOG_Q2] = s->q[2];
    row[LRT_LOG_DY_B] = s->dq[0];
    row[LRT_LOG_DQ1] = s->dq[1];
    row[LRT_LOG_DQ2] = s->dq[2];
    row[LRT_LOG_X_F] = foot[0];
    row[LRT_LOG_Y_F] = foot[1];
    row[LRT_LOG_F_IMP] = f->f_imp;
    row[LRT_LOG_F_F] = f->f_f;
    row[LRT_LOG_TAU_HIP] = tau[0];
    row[LRT_LOG_TAU_KNEE] = tau[1];
    row[LRT_LOG_COM_VELOCITY] = com_velocity;
    row[LRT_LOG_STATUS] = (double)status;
    row[LRT_LOG_LIFECYCLE] = (double)lifecycle;
    row[LRT_LOG_FAULT] = (double)fault;
}

void lrt_sim_log_row(const lrt_plant_params *p, const lrt_plant_state *s, const lrt_foot_force *f,
                     const double tau[2], uint32_t status, int32_t lifecycle, int32_t fault, double t,
                     double row[])
{
    lrt_foot_force unused;
    double foot[2], com_velocity;
    lrt_plant_tick_kinematics(p, s, &unused, foot, &com_velocity);
    log_row_at(s, foot, com_velocity, f, tau, status, lifecycle, fault, t, row);
}

/* The input kinds' components in a sample [q1 q2 dq1 dq2 f_imp f_f]: hip (q1, dq1), knee (q2, dq2),
 * foot force (f_imp, f_f). */
static const int INPUT_COMPONENTS[LRT_INPUT_KINDS][2] = {{0, 2}, {1, 3}, {4, 5}};

void lrt_sim_hold_inputs(const lrt_sensor_params *sp, int64_t tick, const double meas[6], double held[6],
                         int64_t last_valid[LRT_INPUT_KINDS])
{
    int k, c;
    for (k = 0; k < LRT_INPUT_KINDS; ++k) {
        if (tick < sp->silent_from_tick[k]) {
            for (c = 0; c < 2; ++c) held[INPUT_COMPONENTS[k][c]] = meas[INPUT_COMPONENTS[k][c]];
            last_valid[k] = tick;
        }
    }
}

void lrt_sim_leg_law(const lrt_controller *ctl, int64_t tick, const double held[6],
                     const int64_t last_valid[LRT_INPUT_KINDS], lrt_supervisor_input *in, double tau_law[2])
{
    int k;
    in->law_evaluated = 1;
    for (k = 0; k < LRT_INPUT_KINDS; ++k) {
        if (last_valid[k] < 0) {
            in->input_age[k] = -1;
            in->law_evaluated = 0;
        } else {
            const int64_t age = tick - last_valid[k];
            in->input_age[k] = age < INT32_MAX ? (int32_t)age : INT32_MAX;
        }
    }
    in->status = 0;
    tau_law[0] = tau_law[1] = 0.0;
    if (in->law_evaluated) {
        const lrt_joint_state js = {{held[0], held[1]}, {held[2], held[3]}};
        const lrt_foot_force mf = {held[4], held[5]};
        lrt_impedance_output out;
        in->status = lrt_impedance_torque(ctl, &js, &mf, &out);
        tau_law[0] = out.tau[0];
        tau_law[1] = out.tau[1];
    }
    in->q[0] = held[0];
    in->q[1] = held[1];
}

void lrt_sim_nav_init(const lrt_sim_navigation *nav, lrt_sim_nav_state *ns, const lrt_controller *base,
                      lrt_controller *active)
{
    static const lrt_schedule_state none = {0};
    *active = *base;
    if (nav->enabled) {
        lrt_schedule_init(&nav->schedule, &ns->schedule);
        active->gains = nav->schedule.gains[ns->schedule.band];
    } else {
        ns->schedule = none;
    }
    ns->sampled = 0.0;
    ns->sampled_tick = -1;
    ns->estimate = 0.0;
    ns->accepted_tick = -1;
    ns->latched_band = -1;
    ns->latched_time = NAN;
}

int32_t lrt_sim_nav_samples(const lrt_sim_navigation *nav, int64_t tick)
{
    return tick % nav->period_ticks == 0;
}

int32_t lrt_sim_nav_step(const lrt_sim_navigation *nav, lrt_sim_nav_state *ns, int64_t tick, double tick_s,
                         double true_velocity, double f_normal)
{
    lrt_nav_estimate est;
    if (lrt_sim_nav_samples(nav, tick)) {
        ns->sampled = lrt_quantize(true_velocity * (1.0 + nav->error_fraction), nav->resolution);
        ns->sampled_tick = tick;
    }
    est.fresh = 0;
    if (ns->sampled_tick >= 0 && tick == ns->sampled_tick + nav->delay_ticks) {
        ns->estimate = ns->sampled;
        ns->accepted_tick = tick;
        ns->sampled_tick = -1;
        est.fresh = 1;
    }
    est.valid = ns->accepted_tick >= 0 && tick - ns->accepted_tick <= nav->stale_ticks;
    est.descent_velocity = ns->estimate;
    lrt_schedule_step(&nav->schedule, &ns->schedule, f_normal, &est);
    if (ns->schedule.latched && ns->latched_band < 0) {
        ns->latched_band = ns->schedule.band;
        ns->latched_time = (double)tick * tick_s;
    }
    return ns->schedule.band;
}

/* The controller's tick as the node runs it: the held inputs (lrt_sim_hold_inputs), the gain
 * schedule's step (navigation.enabled, on the held normal force), the law on the held inputs
 * (lrt_sim_leg_law), then the supervisor. Writes the command (quantized) and returns the law's
 * status while it is commanded. */
static uint32_t controller_tick(const lrt_sim_config *cfg, lrt_sim_state *st, const double meas[6],
                                double tau[2])
{
    lrt_supervisor_input in;
    double tau_law[2], tau_out[2];
    lrt_sim_hold_inputs(&cfg->sensors, st->tick, meas, st->held, st->last_valid);
    if (cfg->navigation.enabled) {
        const int32_t band = lrt_sim_nav_step(&cfg->navigation, &st->nav, st->tick, cfg->plant.tick_s, st->plant.dq[0],
                                              st->held[4]);
        st->active.gains = cfg->navigation.schedule.gains[band];
    }
    lrt_sim_leg_law(&st->active, st->tick, st->held, st->last_valid, &in, tau_law);
    in.peer_alive = 1;
    in.requests = st->tick == cfg->arm_tick ? LRT_REQUEST_ARM : 0u;
    lrt_supervisor_step(&cfg->supervisor, &st->active, &st->supervisor, &in, tau_law, tau_out);
    tau[0] = lrt_quantize(tau_out[0], cfg->torque_resolution);
    tau[1] = lrt_quantize(tau_out[1], cfg->torque_resolution);
    return st->supervisor.lifecycle == LRT_LIFECYCLE_ACTIVE ? in.status : 0u;
}

int64_t lrt_sim_run(const lrt_sim_config *cfg, lrt_sim_state *st, int64_t n_ticks, double *log)
{
    lrt_plant_state *ps = &st->plant;
    int64_t k;
    if (st->stop_reason != LRT_STOP_NONE) return 0;
    for (k = 0; k < n_ticks; ++k) {
        double row_buf[LRT_LOG_COLUMNS];
        double *row = log != NULL ? log + k * LRT_LOG_COLUMNS : row_buf;
        double truth[6], meas[6], tau[2];
        uint32_t status;
        lrt_foot_force f;
        const double t = (double)st->tick * cfg->plant.tick_s;

        double foot[2], com_velocity;
        lrt_plant_tick_kinematics(&cfg->plant, ps, &f, foot, &com_velocity);
        truth[0] = ps->q[1];
        truth[1] = ps->q[2];
        truth[2] = ps->dq[1];
        truth[3] = ps->dq[2];
        truth[4] = f.f_imp;
        truth[5] = f.f_f;
        lrt_sensors_sample(&cfg->sensors, &st->sensors, truth, meas);

        status = controller_tick(cfg, st, meas, tau);

        log_row_at(ps, foot, com_velocity, &f, tau, status, st->supervisor.lifecycle, st->supervisor.fault, t, row);
        {
            const int32_t liftoffs_before = st->metrics.liftoffs;
            lrt_sim_metrics_update(&st->metrics, cfg->settle_speed, row);
            if (cfg->early_verdict) {
                st->stop_reason = early_verdict(cfg, st, liftoffs_before, row);
                if (st->stop_reason != LRT_STOP_NONE) {
                    ++st->tick;
                    return k + 1;
                }
            }
        }

        lrt_plant_advance(&cfg->plant, ps, tau);
        ++st->tick;
        if (!lrt_plant_state_valid(ps)) {
            st->stop_reason = LRT_STOP_DIVERGED;
            return k + 1;
        }
    }
    return n_ticks;
}
