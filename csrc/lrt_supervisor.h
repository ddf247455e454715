/*
 * lrt_supervisor.h -- the lifecycle of one leg's controller: what the core's status, the age
 * of each input and a silent peer do to the command (docs/supervisor.md).
 *
 * One step per control tick, after lrt_impedance_torque(), called alike by the controller
 * node and by the lockstep simulation:
 *   INACTIVE  commands zero torque; becomes ACTIVE once arming was requested and every
 *             input has been alive (a valid sample within the stale budget) for arm_fresh
 *             consecutive ticks: arm_fresh ticks after the last input's first sample, at most;
 *   ACTIVE    commands the law's torque, unless this tick latches a fault;
 *   FAULT     commands zero torque, latched until a reset request (then INACTIVE: arming
 *             must be requested again).
 * Faults: an input stale for more than stale_budget ticks; a silent peer; a non-finite
 * input or output of the law (at once); a joint beyond its limit by more than
 * joint_limit_margin for joint_limit_hold consecutive ticks; TORQUE_SATURATED or
 * NEAR_SINGULAR only where configured to latch.
 *
 * The caller owns every struct; no clock: every duration is in ticks.
 */
#ifndef LRT_SUPERVISOR_H
#define LRT_SUPERVISOR_H

#include <stdint.h>

#include "lrt_impedance.h"

/* The inputs of one leg, in the order of their frames: hip encoder, knee encoder, foot force. */
enum { LRT_INPUT_HIP = 0, LRT_INPUT_KNEE = 1, LRT_INPUT_FOOT_FORCE = 2, LRT_INPUT_KINDS = 3 };

/* Lifecycle states (the DBC's ControllerStatus.State; 3 is a tripod's DEGRADED: lrt_tripod_lifecycle.h). */
enum { LRT_LIFECYCLE_INACTIVE = 0, LRT_LIFECYCLE_ACTIVE = 1, LRT_LIFECYCLE_FAULT = 2 };

/* Why FAULT latched (ControllerStatus.Fault). */
enum {
    LRT_FAULT_NONE = 0,
    LRT_FAULT_STALE_INPUT = 1,       /* an input older than stale_budget ticks */
    LRT_FAULT_PEER_TIMEOUT = 2,      /* the peer fell silent */
    LRT_FAULT_NONFINITE = 3,         /* NONFINITE_INPUT or NONFINITE_OUTPUT of the law */
    LRT_FAULT_JOINT_LIMIT = 4,       /* beyond a joint limit by the margin, for the hold */
    LRT_FAULT_TORQUE_SATURATED = 5,  /* where latch_torque_saturated */
    LRT_FAULT_NEAR_SINGULAR = 6      /* where latch_near_singular */
};

/* Requests received since the last step (bits); applied in the order reset, disarm, arm. */
enum { LRT_REQUEST_ARM = 1, LRT_REQUEST_DISARM = 2, LRT_REQUEST_RESET = 4 };

/* The supervisor's configuration: configs/lander.yaml's `supervisor:` section, a field per key
 * without its unit (stale_budget <-> supervisor.stale_budget_ticks, lander_rt/cfields.py). */
typedef struct {
    int32_t stale_budget;            /* ticks: an input with no valid sample for longer is stale */
    int32_t arm_fresh;               /* ticks: every input alive this long before arming takes effect */
    double joint_limit_margin;       /* rad: beyond a joint limit by more than this ... */
    int32_t joint_limit_hold;        /* ticks: ... this many consecutive ticks latches FAULT */
    int32_t latch_torque_saturated;  /* 1: TORQUE_SATURATED latches FAULT at once; 0: reported only */
    int32_t latch_near_singular;     /* 1: NEAR_SINGULAR latches FAULT at once; 0: reported only */
} lrt_supervisor_config;

/* The lifecycle and its counters, owned by the caller; lrt_supervisor_init() starts it. */
typedef struct {
    int32_t lifecycle;               /* LRT_LIFECYCLE_* */
    int32_t fault;                   /* LRT_FAULT_*: why FAULT latched; NONE otherwise */
    int32_t arm_requested;           /* 1 once an ARM request arrived (cleared by disarm or reset) */
    int32_t fresh_streak;            /* ticks: consecutive steps with every input alive (within the budget) */
    int32_t beyond_limit;            /* ticks: consecutive ACTIVE steps beyond a joint limit by the margin */
    int64_t tick;                    /* steps taken */
} lrt_supervisor_state;

/* One tick's inputs. */
typedef struct {
    int32_t law_evaluated;           /* 1: status and the law's torque are this tick's; 0: an input has
                                        had no valid sample yet (the law was not run) */
    uint32_t status;                 /* LRT_STATUS_* of this tick's lrt_impedance_torque() */
    double q[2];                     /* rad: the joint angles the law was given */
    int32_t input_age[LRT_INPUT_KINDS]; /* ticks since each input's last valid sample (0: this tick);
                                           -1: none since the start or the last reset */
    int32_t peer_alive;              /* 0: the peer has fallen silent */
    uint32_t requests;               /* LRT_REQUEST_* bits */
} lrt_supervisor_input;

/* Validate a configuration once, at configure time: LRT_CONFIG_OK or LRT_CONFIG_BAD_SUPERVISOR. */
int32_t lrt_supervisor_check(const lrt_supervisor_config *cfg);

/* CRC-32 (as lrt_gains_crc32) of every field of the configuration in struct order, each as a
 * little-endian binary64 (the integers exactly): `lander-rt export-lander`'s LRT_SUPERVISOR_CRC32. */
uint32_t lrt_supervisor_config_crc32(const lrt_supervisor_config *cfg);

/* Start a lifecycle: INACTIVE, no fault, arming requested or not. */
void lrt_supervisor_init(lrt_supervisor_state *s, int32_t arm_requested);

/* One tick: apply the requests, the input ages, the peer and the law's status to the
 * lifecycle; write the command into tau_out (N m): the law's tau_law when ACTIVE, else zero.
 * ctl gives the joint limits. Returns the lifecycle after the step. */
int32_t lrt_supervisor_step(const lrt_supervisor_config *cfg, const lrt_controller *ctl,
                            lrt_supervisor_state *s, const lrt_supervisor_input *in,
                            const double tau_law[2], double tau_out[2]);

#endif /* LRT_SUPERVISOR_H */
