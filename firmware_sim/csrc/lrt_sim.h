/*
 * lrt_sim.h -- the lockstep landing loop (ground side): plant, sensors, the
 * core's impedance law, logging into a caller-owned array, and landing metrics
 * accumulated tick by tick.
 *
 * One tick k, at time t_k = k * tick_s, as the controller node runs it over CAN:
 *   1. the plant's contact force at t_k;
 *   2. the sensors sample (q, dq, f_ex) at t_k, quantize, add force bias and
 *      noise, and deliver the sample of tick k - delay_ticks; an input silent
 *      from its silent_from_tick delivers nothing (its last valid sample is held);
 *   3. the controller: lrt_impedance_torque() on the held samples, then
 *      lrt_supervisor_step() (the arm request arrives at arm_tick); the command
 *      is quantized to torque_resolution;
 *   4. log row k and metrics from the state at t_k and the command;
 *   5. the plant advances to t_{k+1} with the command held;
 *   6. a state that turned non-finite or left the physical bounds of
 *      lrt_plant_state_valid() ends the run (LRT_STOP_DIVERGED).
 */
#ifndef LRT_SIM_H
#define LRT_SIM_H

#include <stdint.h>

#include "lrt_gain_schedule.h"
#include "lrt_impedance.h"
#include "lrt_plant.h"
#include "lrt_supervisor.h"

enum { LRT_SENSOR_MAX_DELAY = 64 };

/* Sensors as the flight computer sees them; all zero = ideal. */
typedef struct {
    double angle_resolution;        /* rad per encoder count (0: exact) */
    double rate_resolution;         /* rad/s per count (0: exact) */
    double force_resolution;        /* N per count (0: exact) */
    double normal_bias;             /* N, added to f_imp */
    double friction_bias;           /* N, added to f_f */
    double normal_noise_std;        /* N, Gaussian */
    double friction_noise_std;      /* N, Gaussian */
    int32_t delay_ticks;            /* 0 .. LRT_SENSOR_MAX_DELAY */
    uint64_t seed;                  /* noise generator seed (any value) */
    int64_t silent_from_tick[LRT_INPUT_KINDS]; /* from this tick the input delivers no valid sample
                                                  (hip, knee, foot force; a large value: never) */
} lrt_sensor_params;

typedef struct {
    double history[LRT_SENSOR_MAX_DELAY + 1][6];  /* ring of samples [q1 q2 dq1 dq2 f_imp f_f] */
    int32_t next;                                 /* slot of the next sample */
    int32_t count;                                /* samples taken, saturating at the ring size */
    uint64_t rng;
} lrt_sensor_state;

/* Columns of one log row. */
enum {
    LRT_LOG_T = 0,            /* s */
    LRT_LOG_Y_B,              /* m */
    LRT_LOG_DY_B,             /* m/s */
    LRT_LOG_Q1,               /* rad */
    LRT_LOG_Q2,               /* rad */
    LRT_LOG_DQ1,              /* rad/s */
    LRT_LOG_DQ2,              /* rad/s */
    LRT_LOG_X_F,              /* m */
    LRT_LOG_Y_F,              /* m */
    LRT_LOG_F_IMP,            /* N: true normal force on the foot, +y */
    LRT_LOG_F_F,              /* N: true friction on the foot, +x */
    LRT_LOG_TAU_HIP,          /* N m: command held over the tick */
    LRT_LOG_TAU_KNEE,         /* N m */
    LRT_LOG_COM_VELOCITY,     /* m/s: whole system, vertical */
    LRT_LOG_STATUS,           /* LRT_STATUS_* bits of the law while its torque is commanded, else 0 */
    LRT_LOG_LIFECYCLE,        /* LRT_LIFECYCLE_* after the tick's supervisor step (-1: not known) */
    LRT_LOG_FAULT,            /* LRT_FAULT_* latched (-1: not known) */
    LRT_LOG_COLUMNS
};

/* Why a run stopped before its last tick (early verdicts of the parameter search). */
enum {
    LRT_STOP_NONE = 0,
    LRT_STOP_ESCAPE = 1,   /* airborne, the whole system's CoM rises faster than the escape velocity */
    LRT_STOP_BOUNCE = 2,   /* airborne below escape, the foot lift or body rise passed its threshold */
    LRT_STOP_SETTLED = 3,  /* foot down and |dy_b| < settle_speed for settle_hold_s */
    LRT_STOP_DIVERGED = 4  /* the plant's state left lrt_plant_state_valid(): always ends the run */
};

/* The navigation estimate and the gain schedule that reads it (docs/schedule.md). The estimate
 * is the body's true velocity dy_b x (1 + error_fraction), sampled at release (tick 0) and every
 * period_ticks after, accepted delay_ticks after its sample, valid for stale_ticks after that. */
typedef struct {
    int32_t enabled;                /* 0: the controller's own gains throughout */
    lrt_gain_schedule schedule;
    double error_fraction;          /* relative error of the estimate */
    int32_t delay_ticks;            /* 0 .. period_ticks - 1 */
    int32_t period_ticks;           /* 100: 10 Hz */
    int32_t stale_ticks;            /* 200: an estimate older than 200 ms is no longer valid */
    double resolution;              /* m/s: the estimate as the controller decodes it (the DBC's 1 mm/s) */
} lrt_sim_navigation;

/* The navigation side of a run: the estimate sampled and accepted, the schedule's selector and
 * latch, the band at the latch. The single leg's loop and the tripod's share it. */
typedef struct {
    lrt_schedule_state schedule;    /* the selector and latch */
    double sampled;                 /* m/s: the estimate sampled, not yet accepted */
    int64_t sampled_tick;           /* -1: none pending */
    double estimate;                /* m/s: the estimate accepted */
    int64_t accepted_tick;          /* -1: none yet */
    int32_t latched_band;           /* the band at the latch (-1: not latched yet) */
    double latched_time;            /* s: when (NaN: not yet) */
} lrt_sim_nav_state;

/* Start a run's navigation side; active: base with the schedule's initial band's gains (navigation
 * enabled), else base itself. */
void lrt_sim_nav_init(const lrt_sim_navigation *nav, lrt_sim_nav_state *ns, const lrt_controller *base,
                      lrt_controller *active);

/* Whether tick samples the estimate (every period_ticks from release): the only ticks at which
 * lrt_sim_nav_step reads true_velocity (a caller may skip computing it on the others). */
int32_t lrt_sim_nav_samples(const lrt_sim_navigation *nav, int64_t tick);

/* One tick of the navigation side at tick (of tick_s seconds): the estimate sampled from the true
 * descent velocity (m/s, the body's, negative down) every period_ticks and accepted delay_ticks
 * later, then the schedule stepped on the sensed normal force f_normal (N; a tripod's: the largest
 * of its legs'). Returns the band whose gains fly this tick. */
int32_t lrt_sim_nav_step(const lrt_sim_navigation *nav, lrt_sim_nav_state *ns, int64_t tick, double tick_s,
                         double true_velocity, double f_normal);

typedef struct {
    lrt_plant_params plant;
    lrt_controller controller;
    lrt_sim_navigation navigation;
    lrt_supervisor_config supervisor;
    lrt_sensor_params sensors;
    double torque_resolution;       /* N m per count of the command (0: exact) */
    int64_t arm_tick;               /* the ground's ARM request arrives at this tick */
    double settle_speed;            /* m/s: |dy_b| below this with the foot down is settled */
    /* Early verdicts (off when early_verdict is 0), each exact, not a prediction: once the
     * foot has left the ground the whole system's CoM is ballistic, so its velocity at
     * liftoff decides escape without integrating the flight; in a flight that cannot escape a
     * bounce is certain once the foot lift or body rise passes its threshold (a later landing
     * that bounces again and escapes is not followed); settled for settle_hold_s ends a run. */
    int32_t early_verdict;
    double release_height;          /* m: y_b at release, for H */
    double fall_height;             /* m: H of sqrt(2 g H); NaN: release height above touchdown */
    double escape_velocity;         /* m/s; NaN: sqrt(2 g H) */
    double max_foot_lift;           /* m: bounce threshold of the foot lift */
    double max_body_rise;           /* m: bounce threshold of the body rise */
    double settle_hold_s;           /* s: settled this long ends the run */
} lrt_sim_config;

/* Landing metrics, accumulated from the state at each tick start. Times in s;
 * "after touchdown" means from the first tick with the foot in the ground. */
typedef struct {
    int32_t touched;
    double touchdown_time;          /* s: foot height interpolated to 0 between two ticks */
    double touchdown_tick_time;     /* s: the first tick with the foot in the ground */
    double touchdown_body_height;   /* m, interpolated like touchdown_time */
    double touchdown_body_velocity; /* m/s: at the last tick before contact, the descent
                                       velocity that reports quote */
    double touchdown_foot_x;        /* m */
    double max_foot_lift;           /* m: highest foot above ground after touchdown */
    double max_body_rise;           /* m: highest y_b above touchdown_body_height */
    double max_slip;                /* m: largest |x_f - touchdown_foot_x| after touchdown */
    double peak_torque[2];          /* N m, |tau| */
    double peak_torque_time[2];
    double peak_f_imp;              /* N */
    double peak_f_imp_time;
    double min_f_imp;               /* N: most negative (pulling) normal force */
    int32_t liftoffs;               /* foot ground -> air transitions after touchdown */
    int32_t airborne;               /* the foot is out of the ground after touchdown */
    double first_liftoff_time;
    double last_touchdown_time;     /* start of the latest ground contact */
    double max_airborne_com_velocity; /* m/s: highest upward CoM velocity while airborne; the
                                         verdict compares it with the escape velocity */
    double max_airborne_com_velocity_time;
    double last_unsettled_time;     /* latest tick not (foot down and |dy_b| < settle_speed) */
    double activation_time;         /* s: the first tick the controller was ACTIVE (NaN: never) */
    double first_fault_time;        /* s: the first tick in FAULT (NaN: never) */
    int32_t first_fault;            /* LRT_FAULT_* latched then (0: none) */
    uint32_t status_union;          /* OR of the law's status bits */
    int64_t saturated_ticks;
    double previous[LRT_LOG_COLUMNS]; /* the last tick's row (for the touchdown interpolation) */
} lrt_sim_metrics;

typedef struct {
    lrt_plant_state plant;
    lrt_sensor_state sensors;
    lrt_supervisor_state supervisor;
    double held[6];                 /* the last valid sample of each input [q1 q2 dq1 dq2 f_imp f_f] */
    int64_t last_valid[LRT_INPUT_KINDS]; /* tick of each input's last valid sample; -1: none yet */
    lrt_sim_metrics metrics;
    lrt_controller active;          /* the controller with the gains in use this tick */
    lrt_sim_nav_state nav;          /* the estimate and the schedule (navigation.enabled) */
    int64_t tick;
    int32_t stop_reason;            /* LRT_STOP_*: an early verdict or a divergence ended the run */
    double predicted_rise;          /* m: v_cm^2 / 2g at the latest liftoff (the CoM's ballistic rise) */
} lrt_sim_state;

/* Start a run: plant at rest in its joints, body at y_b (m) moving at dy_b (m/s). */
void lrt_sim_init(const lrt_sim_config *cfg, lrt_sim_state *st, double y_b, double dy_b,
                  const double q_joint[2]);

/* Run n_ticks ticks; if log is not NULL it receives n_ticks rows of
 * LRT_LOG_COLUMNS doubles. Returns the ticks run: fewer when an early verdict stopped
 * the run (st->stop_reason), after which it runs no more. Can be called repeatedly. */
int64_t lrt_sim_run(const lrt_sim_config *cfg, lrt_sim_state *st, int64_t n_ticks, double *log);

/* The pieces of one tick, for a caller that steps the plant itself (the plant-emulator
 * process): the log row of a state, the force on the foot and the command held over the
 * tick; and the metrics, reset once and updated with each row. */
void lrt_sim_log_row(const lrt_plant_params *p, const lrt_plant_state *s, const lrt_foot_force *f,
                     const double tau[2], uint32_t status, int32_t lifecycle, int32_t fault, double t,
                     double row[]);
void lrt_sim_metrics_reset(lrt_sim_metrics *m);
void lrt_sim_metrics_update(lrt_sim_metrics *m, double settle_speed, const double row[]);

/* One leg's inputs at a tick, as the controller takes them: each input's valid sample from meas
 * into held (an input silent from its sp->silent_from_tick keeps its last one, last_valid its
 * tick). Then the law on the held samples: the ages, law_evaluated and q into in, in->status and
 * tau_law (zero while an input has had no valid sample). in's peer_alive and requests are the
 * caller's. Between the two, held[4] is the normal force a gain schedule steps on. */
void lrt_sim_hold_inputs(const lrt_sensor_params *sp, int64_t tick, const double meas[6], double held[6],
                         int64_t last_valid[LRT_INPUT_KINDS]);
void lrt_sim_leg_law(const lrt_controller *ctl, int64_t tick, const double held[6],
                     const int64_t last_valid[LRT_INPUT_KINDS], lrt_supervisor_input *in, double tau_law[2]);

/* x rounded to the nearest multiple of resolution (resolution 0: x itself). */
double lrt_quantize(double x, double resolution);

/* One sensor sample in, the delayed, quantized, noisy one out (exposed for tests). */
void lrt_sensors_sample(const lrt_sensor_params *p, lrt_sensor_state *s, const double truth[6],
                        double measured[6]);
void lrt_sensors_init(const lrt_sensor_params *p, lrt_sensor_state *s);

#endif /* LRT_SIM_H */
