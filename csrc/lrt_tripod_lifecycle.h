/*
 * lrt_tripod_lifecycle.h -- one lifecycle for a tripod's three legs, composed of three
 * lrt_supervisor steps (docs/supervisor.md, "Three legs").
 *
 * One step per control tick, after each leg's lrt_impedance_torque(), called alike by the
 * controller node and by the lockstep simulation:
 *   - the legs arm together: an ARM request takes effect on the first tick on which every
 *     leg not in FAULT would become ACTIVE (each leg's own rule: every input alive for
 *     arm_fresh ticks, the law evaluated), and on that tick all of them do;
 *   - a leg's fault does what leg_fault_policy says to the others:
 *       ISOLATE  the faulted leg commands zero torque (its own FAULT); the others go on;
 *                the lander is DEGRADED while one or two legs are in FAULT, FAULT when all three;
 *       ALL      from the faulting tick every leg commands zero torque and the others are
 *                disarmed: the lander is FAULT, latched until a RESET request;
 *   - requests (reset, disarm, arm) are the lander's, applied to every leg.
 * The lander's lifecycle: INACTIVE (no leg ACTIVE, none in FAULT), ACTIVE (all three),
 * FAULT (as above), DEGRADED otherwise.
 *
 * The caller owns every struct; no clock: every duration is in ticks.
 */
#ifndef LRT_TRIPOD_LIFECYCLE_H
#define LRT_TRIPOD_LIFECYCLE_H

#include <stdint.h>

#include "lrt_impedance.h"
#include "lrt_supervisor.h"

enum { LRT_TRIPOD_LEGS = 3 };

/* The lander's lifecycle: the leg's INACTIVE, ACTIVE, FAULT and this (ControllerStatus.State 3). */
enum { LRT_LIFECYCLE_DEGRADED = 3 };

/* What one leg's fault does to the others. */
enum { LRT_LEG_FAULT_ISOLATE = 0, LRT_LEG_FAULT_ALL = 1 };

/* configs/lander.yaml's `tripod_lifecycle:` section (lander_rt/config.py). */
typedef struct {
    int32_t leg_fault_policy;        /* LRT_LEG_FAULT_* */
} lrt_tripod_lifecycle_config;

typedef struct {
    lrt_supervisor_state leg[LRT_TRIPOD_LEGS]; /* each leg's own lifecycle */
    int32_t lifecycle;               /* the lander's: LRT_LIFECYCLE_* */
    int32_t arm_requested;           /* 1 once an ARM request arrived (cleared by disarm or reset) */
    int32_t all_latched;             /* ALL: a leg faulted, every leg held at zero until a reset */
    uint32_t faulted_legs;           /* bit i: leg i in FAULT after the last step */
    int64_t tick;                    /* steps taken */
} lrt_tripod_lifecycle_state;

/* Validate once, at configure time: LRT_CONFIG_OK or LRT_CONFIG_BAD_SUPERVISOR. */
int32_t lrt_tripod_lifecycle_check(const lrt_tripod_lifecycle_config *cfg);

/* CRC-32 (as lrt_gains_crc32) of the configuration's fields as little-endian binary64 (the policy
 * exactly): `lander-rt export-lander`'s LRT_TRIPOD_LIFECYCLE_CRC32. */
uint32_t lrt_tripod_lifecycle_config_crc32(const lrt_tripod_lifecycle_config *cfg);

/* Start: every leg INACTIVE, no fault, arming requested or not. */
void lrt_tripod_lifecycle_init(lrt_tripod_lifecycle_state *s, int32_t arm_requested);

/* One tick. in[i] is leg i's input as lrt_supervisor_step takes it (its requests field is
 * ignored: requests are the lander's); tau_law and tau_out are [hip 0, knee 0, hip 1, knee 1,
 * hip 2, knee 2] (N m): each leg's law and its command. ctl gives the joint limits (the three
 * legs are alike). Returns the lander's lifecycle after the step. */
int32_t lrt_tripod_lifecycle_step(const lrt_tripod_lifecycle_config *cfg, const lrt_supervisor_config *leg_cfg,
                                  const lrt_controller *ctl, lrt_tripod_lifecycle_state *s,
                                  const lrt_supervisor_input in[LRT_TRIPOD_LEGS], uint32_t requests,
                                  const double tau_law[2 * LRT_TRIPOD_LEGS], double tau_out[2 * LRT_TRIPOD_LEGS]);

#endif /* LRT_TRIPOD_LIFECYCLE_H */
