/*
 * lrt_tripod_lifecycle.c -- three legs' supervisor steps as one lifecycle (lrt_tripod_lifecycle.h).
 */
#include "lrt_tripod_lifecycle.h"

int32_t lrt_tripod_lifecycle_check(const lrt_tripod_lifecycle_config *cfg)
{
    return (cfg->leg_fault_policy == LRT_LEG_FAULT_ISOLATE || cfg->leg_fault_policy == LRT_LEG_FAULT_ALL)
               ? LRT_CONFIG_OK
               : LRT_CONFIG_BAD_SUPERVISOR;
}

uint32_t lrt_tripod_lifecycle_config_crc32(const lrt_tripod_lifecycle_config *cfg)
{
    return lrt_crc32_double(0u, (double)cfg->leg_fault_policy);
}

void lrt_tripod_lifecycle_init(lrt_tripod_lifecycle_state *s, int32_t arm_requested)
{
    int i;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        lrt_supervisor_init(&s->leg[i], 0);
    }
    s->lifecycle = LRT_LIFECYCLE_INACTIVE;
    s->arm_requested = 0;
    if (arm_requested != 0) {
        s->arm_requested = 1;
    }
    s->all_latched = 0;
    s->faulted_legs = 0u;
    s->tick = 0;
}

/* Whether every leg not ACTIVE and not faulting this tick would become ACTIVE if armed now:
 * each leg's own step, tried on a copy of its state with the ARM request. */
static int32_t legs_ready(const lrt_supervisor_config *leg_cfg, const lrt_controller *ctl,
                          const lrt_tripod_lifecycle_state *s, const lrt_supervisor_input in[LRT_TRIPOD_LEGS],
                          const double tau_law[2 * LRT_TRIPOD_LEGS], uint32_t leg_requests)
{
    int i;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        lrt_supervisor_state trial = s->leg[i];
        lrt_supervisor_input trial_in = in[i];
        double discard[2];
        trial_in.requests = leg_requests | (uint32_t)LRT_REQUEST_ARM;
        if (lrt_supervisor_step(leg_cfg, ctl, &trial, &trial_in, &tau_law[2 * i], discard) == LRT_LIFECYCLE_INACTIVE) {
            return 0;
        }
    }
    return 1;
}

int32_t lrt_tripod_lifecycle_step(const lrt_tripod_lifecycle_config *cfg, const lrt_supervisor_config *leg_cfg,
                                  const lrt_controller *ctl, lrt_tripod_lifecycle_state *s,
                                  const lrt_supervisor_input in[LRT_TRIPOD_LEGS], uint32_t requests,
                                  const double tau_law[2 * LRT_TRIPOD_LEGS], double tau_out[2 * LRT_TRIPOD_LEGS])
{
    uint32_t leg_requests = requests & ((uint32_t)LRT_REQUEST_RESET | (uint32_t)LRT_REQUEST_DISARM);
    int active = 0;
    int inactive = 0;
    int i;
    ++s->tick;
    if ((requests & (uint32_t)LRT_REQUEST_RESET) != 0u) {
        s->arm_requested = 0;
        s->all_latched = 0;
    }
    if ((requests & (uint32_t)LRT_REQUEST_DISARM) != 0u) {
        s->arm_requested = 0;
    }
    if ((requests & (uint32_t)LRT_REQUEST_ARM) != 0u) {
        s->arm_requested = 1;
    }
    if (s->all_latched != 0) {
        leg_requests |= (uint32_t)LRT_REQUEST_DISARM; /* ALL: the healthy legs wait for a reset, disarmed */
    } else if ((s->arm_requested != 0) && (legs_ready(leg_cfg, ctl, s, in, tau_law, leg_requests) != 0)) {
        leg_requests |= (uint32_t)LRT_REQUEST_ARM;
    } else {
        /* not armed, or a leg not ready: the requests as they came */
    }
    s->faulted_legs = 0u;
    for (i = 0; i < LRT_TRIPOD_LEGS; ++i) {
        lrt_supervisor_input leg_in = in[i];
        int32_t lifecycle;
        leg_in.requests = leg_requests;
        lifecycle = lrt_supervisor_step(leg_cfg, ctl, &s->leg[i], &leg_in, &tau_law[2 * i], &tau_out[2 * i]);
        if (lifecycle == LRT_LIFECYCLE_FAULT) {
            s->faulted_legs |= 1u << (uint32_t)i;
        }
        if (lifecycle == LRT_LIFECYCLE_ACTIVE) {
            ++active;
        }
        if (lifecycle == LRT_LIFECYCLE_INACTIVE) {
            ++inactive;
        }
    }
    if ((cfg->leg_fault_policy == LRT_LEG_FAULT_ALL) && (s->faulted_legs != 0u)) {
        s->all_latched = 1;
    }
    if (s->all_latched != 0) {
        for (i = 0; i < 2 * LRT_TRIPOD_LEGS; ++i) {
            tau_out[i] = 0.0;
        }
        s->lifecycle = LRT_LIFECYCLE_FAULT;
    } else if (s->faulted_legs == ((1u << (uint32_t)LRT_TRIPOD_LEGS) - 1u)) {
        s->lifecycle = LRT_LIFECYCLE_FAULT;
    } else if (active == LRT_TRIPOD_LEGS) {
        s->lifecycle = LRT_LIFECYCLE_ACTIVE;
    } else if (inactive == LRT_TRIPOD_LEGS) {
        s->lifecycle = LRT_LIFECYCLE_INACTIVE;
    } else {
        s->lifecycle = LRT_LIFECYCLE_DEGRADED;
    }
    return s->lifecycle;
}
