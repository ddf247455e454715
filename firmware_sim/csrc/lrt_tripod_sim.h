/*
 * lrt_tripod_sim.h -- the tripod's lockstep landing loop (ground side): the tripod plant,
 * each leg's sensors and the core's law, the lander's lifecycle over the three, logging
 * into a caller-owned array, and landing metrics accumulated tick by tick.
 *
 * One tick k, at t_k = k * tick_s, as a controller node runs it over CAN:
 *   1. each foot's contact force at t_k (lrt_tripod_feet), resolved in its leg's frame;
 *   2. each leg's sensors sample [q1 q2 dq1 dq2 f_imp f_f] at t_k (the single leg's model,
 *      lrt_sensors_sample, with that leg's parameters); an input silent from its
 *      silent_from_tick delivers nothing (its last valid sample is held);
 *   3. each leg's law (lrt_impedance_torque, the single-leg model: m_b = m_l / 3) on its held
 *      samples, then lrt_tripod_lifecycle_step over the three (the ARM request arrives at
 *      arm_tick); the commands are quantized to torque_resolution;
 *   4. log row k and metrics from the state at t_k and the commands;
 *   5. the plant advances to t_{k+1} with the commands held;
 *   6. a state that lrt_tripod_state_valid() refuses ends the run (LRT_STOP_DIVERGED).
 * The law does not use the body's attitude or rates; they are logged (what an IMU gives).
 */
#ifndef LRT_TRIPOD_SIM_H
#define LRT_TRIPOD_SIM_H

#include <stdint.h>

#include "lrt_impedance.h"
#include "lrt_sim.h"
#include "lrt_supervisor.h"
#include "lrt_tripod.h"
#include "lrt_tripod_lifecycle.h"

/* Columns of one leg's block of a log row. */
enum {
    LRT_TRIPOD_LEG_Q1 = 0,        /* rad */
    LRT_TRIPOD_LEG_Q2,            /* rad */
    LRT_TRIPOD_LEG_DQ1,           /* rad/s */
    LRT_TRIPOD_LEG_DQ2,           /* rad/s */
    LRT_TRIPOD_LEG_FOOT_X,        /* m, world */
    LRT_TRIPOD_LEG_FOOT_Y,        /* m */
    LRT_TRIPOD_LEG_FOOT_Z,        /* m */
    LRT_TRIPOD_LEG_FOOT_LIFT,     /* m: the foot's height above its ground along the normal (< 0: in it) */
    LRT_TRIPOD_LEG_F_IMP,         /* N: true normal input, leg frame +y */
    LRT_TRIPOD_LEG_F_F,           /* N: true friction input, leg frame +x */
    LRT_TRIPOD_LEG_F_OUT,         /* N: the force out of the leg's plane, leg frame +z */
    LRT_TRIPOD_LEG_TAU_HIP,       /* N m: command held over the tick */
    LRT_TRIPOD_LEG_TAU_KNEE,      /* N m */
    LRT_TRIPOD_LEG_STATUS,        /* LRT_STATUS_* of the law while its torque is commanded, else 0 */
    LRT_TRIPOD_LEG_LIFECYCLE,     /* the leg's LRT_LIFECYCLE_* after the tick */
    LRT_TRIPOD_LEG_FAULT,         /* the leg's LRT_FAULT_* */
    LRT_TRIPOD_LEG_COLUMNS
};

/* Columns of a log row: the body, the whole system's CoM, the lander's lifecycle, then
 * LRT_TRIPOD_LEGS blocks of LRT_TRIPOD_LEG_COLUMNS from LRT_TRIPOD_LOG_LEG0. */
enum {
    LRT_TRIPOD_LOG_T = 0,         /* s */
    LRT_TRIPOD_LOG_BODY_X,        /* m: body CoM, world */
    LRT_TRIPOD_LOG_BODY_Y,
    LRT_TRIPOD_LOG_BODY_Z,
    LRT_TRIPOD_LOG_QW,            /* attitude, unit quaternion body to world */
    LRT_TRIPOD_LOG_QX,
    LRT_TRIPOD_LOG_QY,
    LRT_TRIPOD_LOG_QZ,
    LRT_TRIPOD_LOG_RATE_X,        /* rad/s: body angular velocity, body frame (the IMU's gyro) */
    LRT_TRIPOD_LOG_RATE_Y,
    LRT_TRIPOD_LOG_RATE_Z,
    LRT_TRIPOD_LOG_TILT,          /* rad: the body axis from the ground normal */
    LRT_TRIPOD_LOG_COM_X,         /* m: the whole system's CoM, world */
    LRT_TRIPOD_LOG_COM_Y,
    LRT_TRIPOD_LOG_COM_Z,
    LRT_TRIPOD_LOG_COM_VX,        /* m/s */
    LRT_TRIPOD_LOG_COM_VY,
    LRT_TRIPOD_LOG_COM_VZ,
    LRT_TRIPOD_LOG_LIFECYCLE,     /* the lander's LRT_LIFECYCLE_* after the tick */
    LRT_TRIPOD_LOG_BODY_FORCE,    /* N: the ground's normal force on the body (0: it does not touch) */
    LRT_TRIPOD_LOG_BODY_LOWEST,   /* m: its lowest point above the ground plane (< 0: in it); while no
                                     point can reach the plane, a lower bound (the CoM's height less the
                                     body's reach) */
    LRT_TRIPOD_LOG_LEG0,
    LRT_TRIPOD_LOG_COLUMNS = LRT_TRIPOD_LOG_LEG0 + LRT_TRIPOD_LEGS * LRT_TRIPOD_LEG_COLUMNS
};

/* Why a run stopped before its last tick (early verdicts of an envelope sweep). */
enum { LRT_TRIPOD_STOP_TIP_OVER = 5 };  /* beside lrt_sim.h's LRT_STOP_* */

typedef struct {
    lrt_tripod_params plant;
    lrt_controller controller;          /* every leg's: the single-leg model and gains */
    lrt_sim_navigation navigation;      /* a gain schedule (lrt_sim.h): one lander-wide selection, on the
                                           largest sensed normal force of the legs; the estimate is of the
                                           whole CoM's vertical velocity */
    lrt_supervisor_config supervisor;   /* every leg's */
    lrt_tripod_lifecycle_config lifecycle;
    lrt_sensor_params sensors[LRT_TRIPOD_LEGS];
    double torque_resolution;           /* N m per count of the command (0: exact) */
    int64_t arm_tick;                   /* the ARM request arrives at this tick */
    /* Verdict settings (the metrics use them). */
    double settle_speed;                /* m/s: |v_CoM| below this ... */
    double settle_rate;                 /* rad/s: ... and |omega| below this, every foot down: settled */
    double tip_angle;                   /* rad: the body axis beyond this from the ground normal tips over */
    double tip_time;                    /* s: the CoM outside the feet's triangle this long, a foot down */
    /* Early verdicts (off when early_verdict is 0), each certain once reached: escape when the
     * last foot lifts off (the CoM is then ballistic); tip-over once either tip-over rule holds
     * (what the lander does after tipping is not followed); settled for settle_hold_s. */
    int32_t early_verdict;
    double release_height;              /* m: the CoM's height at release, for H */
    double fall_height;                 /* m: H of sqrt(2 g H); NaN: release height above first touchdown */
    double escape_velocity;             /* m/s; NaN: sqrt(2 g H) */
    double settle_hold_s;
} lrt_tripod_sim_config;

/* Landing metrics, from the state at each tick start; "after touchdown": from the first tick
 * with a foot in the ground. Heights are along -gravity (world y). */
typedef struct {
    int32_t touched;                    /* a foot has touched down */
    int32_t first_leg;                  /* the leg whose foot touched first (lowest index on a tie) */
    double touchdown_time;              /* s: the first tick with a foot in the ground */
    double touchdown_com_height;        /* m: the whole CoM's height then */
    double touchdown_com_velocity;      /* m/s: its vertical velocity at the tick before */
    double max_com_rise;                /* m: highest CoM height above touchdown_com_height */
    int32_t foot_touched[LRT_TRIPOD_LEGS];
    double foot_touchdown_time[LRT_TRIPOD_LEGS];
    double max_foot_lift[LRT_TRIPOD_LEGS]; /* m: highest lift after the foot's own first touchdown */
    int32_t liftoffs[LRT_TRIPOD_LEGS];  /* ground -> air after its touchdown */
    int32_t feet_down;                  /* feet in the ground at the last tick */
    int32_t airborne_after_touchdown;   /* every foot in the air after a touchdown (now) */
    int32_t flights;                    /* times the lander left the ground (every foot and the body) after a touchdown */
    double max_airborne_com_velocity;   /* m/s: highest upward CoM velocity in flight */
    double max_airborne_com_velocity_time;
    double max_tilt;                    /* rad: from the ground normal */
    double max_tilt_time;
    double outside_time;                /* s: the CoM's projection outside the feet's triangle, a foot down, now */
    double max_outside_time;
    double tip_over_time;               /* s: when a tip-over rule first held (NaN: never) */
    int32_t tip_over_rule;              /* 0 none, 1 tilt, 2 outside the triangle */
    double last_unsettled_time;         /* latest tick not settled */
    double peak_torque[2 * LRT_TRIPOD_LEGS];     /* N m, |tau| */
    double peak_torque_time[2 * LRT_TRIPOD_LEGS];
    double peak_f_imp[LRT_TRIPOD_LEGS];  /* N */
    double peak_f_imp_time[LRT_TRIPOD_LEGS];
    double min_f_imp[LRT_TRIPOD_LEGS];   /* N: most pulling */
    double max_slip[LRT_TRIPOD_LEGS];    /* m: the foot's largest horizontal distance from its first touchdown point */
    double touchdown_foot[LRT_TRIPOD_LEGS][3];
    double body_strike_time;            /* s: the first tick the body itself touched the ground (NaN: never) */
    double peak_body_force;             /* N: the ground's largest normal force on the body */
    double activation_time;             /* s: the first tick the lander was ACTIVE (NaN: never) */
    double degraded_time;               /* s: the first tick DEGRADED (NaN: never) */
    double first_fault_time;            /* s: the first tick a leg was in FAULT (NaN: never) */
    int32_t first_fault_leg;            /* -1: none */
    int32_t first_fault;                /* its LRT_FAULT_* */
    uint32_t status_union;              /* OR of every leg's law status */
    int64_t saturated_ticks;            /* ticks with a leg's torque saturated */
} lrt_tripod_metrics;

typedef struct {
    lrt_tripod_state plant;
    lrt_sensor_state sensors[LRT_TRIPOD_LEGS];
    lrt_tripod_lifecycle_state lifecycle;
    double held[LRT_TRIPOD_LEGS][6];    /* each leg's last valid sample of each input */
    int64_t last_valid[LRT_TRIPOD_LEGS][LRT_INPUT_KINDS]; /* tick of the last valid sample; -1: none */
    lrt_tripod_metrics metrics;
    lrt_controller active;              /* every leg's controller with the gains in use this tick */
    lrt_sim_nav_state nav;              /* the estimate and the schedule (navigation.enabled) */
    double last_row[LRT_TRIPOD_LOG_COLUMNS]; /* the last tick's row */
    int64_t tick;
    int32_t stop_reason;                /* LRT_STOP_* or LRT_TRIPOD_STOP_TIP_OVER */
} lrt_tripod_sim_state;

/* Start a run: the plant as lrt_tripod_init places it (joints at rest at q). */
void lrt_tripod_sim_init(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, const double position[3],
                         const double attitude[4], const double world_velocity[3], const double rate[3],
                         const double q[6]);

/* Run n_ticks ticks; if log is not NULL it receives the rows (LRT_TRIPOD_LOG_COLUMNS doubles
 * each). Returns the ticks run: fewer once an early verdict or a divergence stopped the run,
 * after which it runs no more. Can be called repeatedly. */
int64_t lrt_tripod_sim_run(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, int64_t n_ticks,
                           double *log);

/* The plant's side of one tick for a controller elsewhere (the plant emulator over CAN), in
 * the order of lrt_tripod_sim_run's steps 1-2 and 4-6: lrt_tripod_sim_sense gives each leg's
 * sensor sample at t_k (meas[i]: q1 q2 dq1 dq2 f_imp f_f of leg i, before any frame
 * quantization); lrt_tripod_sim_apply logs row k (row: LRT_TRIPOD_LOG_COLUMNS doubles) with the
 * commands tau [hip 0, knee 0, ... knee 2] (N m), each leg's law status as its command frame
 * carried it, and the controller's lifecycle as last heard ([lander, leg 0 lifecycle, leg 0
 * fault, leg 1 ..., leg 2 fault]), updates the metrics and advances to t_{k+1}. Returns 0 once
 * the state is no longer valid (diverged: stop_reason LRT_STOP_DIVERGED), else 1. */
void lrt_tripod_sim_sense(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st,
                          double meas[LRT_TRIPOD_LEGS][6]);
int32_t lrt_tripod_sim_apply(const lrt_tripod_sim_config *cfg, lrt_tripod_sim_state *st, const double tau[6],
                             const uint32_t status[3], const int32_t lifecycle[7], double row[]);

/* The metrics, reset once and updated with each row (for a caller that steps the plant itself). */
void lrt_tripod_metrics_reset(lrt_tripod_metrics *m);
void lrt_tripod_metrics_update(const lrt_tripod_sim_config *cfg, lrt_tripod_metrics *m, const double row[]);

/* Whether the point (x, z) lies in the triangle of the corners [x0 z0 x1 z1 x2 z2] (edges included). */
int32_t lrt_inside_triangle(const double point[2], const double corners[6]);

#endif /* LRT_TRIPOD_SIM_H */
