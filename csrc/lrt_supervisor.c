/*
 * lrt_supervisor.c -- the lifecycle step (lrt_supervisor.h, docs/supervisor.md).
 */
#include "lrt_supervisor.h"

#include <stdbool.h>

#include "lrt_bounds.h"

int32_t lrt_supervisor_check(const lrt_supervisor_config *cfg)
{
#define LRT_CHECK_SUPERVISOR_BOUND(field, code, lo, lo_closed, hi, hi_closed) \
    if (lrt_within_bounds((double)cfg->field, (lo), (lo_closed), (hi), (hi_closed)) == 0) { \
        return (code); \
    }
    LRT_SUPERVISOR_BOUNDS(LRT_CHECK_SUPERVISOR_BOUND)
    return LRT_CONFIG_OK;
}

uint32_t lrt_supervisor_config_crc32(const lrt_supervisor_config *cfg)
{
    const double fields[6] = {(double)cfg->stale_budget, (double)cfg->arm_fresh, cfg->joint_limit_margin,
                              (double)cfg->joint_limit_hold, (double)cfg->latch_torque_saturated,
                              (double)cfg->latch_near_singular};
    uint32_t crc = 0u;
    size_t i;
    for (i = 0; i < (sizeof(fields) / sizeof(fields[0])); ++i) {
        crc = lrt_crc32_double(crc, fields[i]);
    }
    return crc;
}

void lrt_supervisor_init(lrt_supervisor_state *s, int32_t arm_requested)
{
    s->lifecycle = LRT_LIFECYCLE_INACTIVE;
    s->fault = LRT_FAULT_NONE;
    s->arm_requested = 0;
    if (arm_requested != 0) {
        s->arm_requested = 1;
    }
    s->fresh_streak = 0;
    s->beyond_limit = 0;
    s->tick = 0;
}

static void enter(lrt_supervisor_state *s, int32_t lifecycle, int32_t fault)
{
    if (lifecycle != s->lifecycle || fault != s->fault) {
        s->lifecycle = lifecycle;
        s->fault = fault;
        s->fresh_streak = 0;
        s->beyond_limit = 0;
    }
}

static void apply_requests(lrt_supervisor_state *s, uint32_t requests)
{
    if (((requests & (uint32_t)LRT_REQUEST_RESET) != 0u) && (s->lifecycle == LRT_LIFECYCLE_FAULT)) {
        s->arm_requested = 0;
        enter(s, LRT_LIFECYCLE_INACTIVE, LRT_FAULT_NONE);
    }
    if ((requests & (uint32_t)LRT_REQUEST_DISARM) != 0u) {
        s->arm_requested = 0;
        if (s->lifecycle == LRT_LIFECYCLE_ACTIVE) {
            enter(s, LRT_LIFECYCLE_INACTIVE, LRT_FAULT_NONE);
        }
    }
    if ((requests & (uint32_t)LRT_REQUEST_ARM) != 0u) {
        s->arm_requested = 1;
    }
}

/* The fault this tick's inputs latch before the law is considered, or NONE. */
static int32_t input_fault(const lrt_supervisor_config *cfg, const lrt_supervisor_input *in)
{
    int k;
    if (!in->peer_alive) return LRT_FAULT_PEER_TIMEOUT;
    for (k = 0; k < LRT_INPUT_KINDS; ++k) {
        if (in->input_age[k] > cfg->stale_budget) return LRT_FAULT_STALE_INPUT;
    }
    return LRT_FAULT_NONE;
}

/* Every input has a valid sample no older than the stale budget: what staying ACTIVE needs. A
 * newer sample on every tick is not asked for: three buses' frames straddle a node's reads at
 * random, and a streak that a tick of jitter broke did not end in 3 s over three buses. */
static bool all_alive(const lrt_supervisor_config *cfg, const lrt_supervisor_input *in)
{
    int k;
    for (k = 0; k < LRT_INPUT_KINDS; ++k) {
        if (in->input_age[k] < 0 || in->input_age[k] > cfg->stale_budget) return false;
    }
    return true;
}

static bool beyond_joint_limit(const lrt_supervisor_config *cfg, const lrt_controller *ctl, const double q[2])
{
    int i;
    for (i = 0; i < 2; ++i) {
        if (q[i] < ctl->joint_min[i] - cfg->joint_limit_margin || q[i] > ctl->joint_max[i] + cfg->joint_limit_margin) {
            return true;
        }
    }
    return false;
}

/* The fault the law's status latches for an ACTIVE leg this tick, or NONE. */
static int32_t law_fault(const lrt_supervisor_config *cfg, const lrt_controller *ctl, lrt_supervisor_state *s,
                         const lrt_supervisor_input *in)
{
    if ((in->status & ((uint32_t)LRT_STATUS_NONFINITE_INPUT | (uint32_t)LRT_STATUS_NONFINITE_OUTPUT)) != 0u) {
        return LRT_FAULT_NONFINITE;
    }
    if (!beyond_joint_limit(cfg, ctl, in->q)) {
        s->beyond_limit = 0;
    } else if (s->beyond_limit < cfg->joint_limit_hold) {
        ++s->beyond_limit;
    } else {
        /* held at the hold: no overflow on a long excursion */
    }
    if (s->beyond_limit >= cfg->joint_limit_hold) return LRT_FAULT_JOINT_LIMIT;
    if (cfg->latch_torque_saturated && (in->status & LRT_STATUS_TORQUE_SATURATED)) return LRT_FAULT_TORQUE_SATURATED;
    if (cfg->latch_near_singular && (in->status & LRT_STATUS_NEAR_SINGULAR)) return LRT_FAULT_NEAR_SINGULAR;
    return LRT_FAULT_NONE;
}

int32_t lrt_supervisor_step(const lrt_supervisor_config *cfg, const lrt_controller *ctl,
                            lrt_supervisor_state *s, const lrt_supervisor_input *in,
                            const double tau_law[2], double tau_out[2])
{
    int32_t fault;
    tau_out[0] = 0.0;
    tau_out[1] = 0.0;
    ++s->tick;
    apply_requests(s, in->requests);
    if (s->lifecycle != LRT_LIFECYCLE_FAULT) {
        fault = input_fault(cfg, in);
        if (fault != LRT_FAULT_NONE) {
            enter(s, LRT_LIFECYCLE_FAULT, fault);
        }
    }
    if (s->lifecycle == LRT_LIFECYCLE_FAULT) return s->lifecycle;
    if (!all_alive(cfg, in)) {
        s->fresh_streak = 0;
    } else if (s->fresh_streak < cfg->arm_fresh) {
        ++s->fresh_streak;
    } else {
        /* saturated: no overflow on a long wait */
    }
    if (s->lifecycle == LRT_LIFECYCLE_INACTIVE) {
        if (!(s->arm_requested && in->law_evaluated && s->fresh_streak >= cfg->arm_fresh)) return s->lifecycle;
        enter(s, LRT_LIFECYCLE_ACTIVE, LRT_FAULT_NONE);
    }
    fault = law_fault(cfg, ctl, s, in);
    if (fault != LRT_FAULT_NONE) {
        enter(s, LRT_LIFECYCLE_FAULT, fault);
        return s->lifecycle;
    }
    tau_out[0] = tau_law[0];
    tau_out[1] = tau_law[1];
    return s->lifecycle;
}
