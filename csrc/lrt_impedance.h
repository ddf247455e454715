/*
 * lrt_impedance.h -- the impedance law of Eqs. (9)-(14) for one leg, with
 * torque saturation, a knee-singularity guard and non-finite input handling.
 *
 * The caller owns every struct. Check a controller once with
 * lrt_controller_check() when it is configured; lrt_impedance_torque() then
 * trusts it and reports per-tick faults as status bits, never as NaN torques.
 */
#ifndef LRT_IMPEDANCE_H
#define LRT_IMPEDANCE_H

#include <stddef.h>
#include <stdint.h>

#include "lrt_model.h"

/* Sign of the normal force driving the vertical impedance filter, Eqs. (9)
 * and (13) (docs/model.md §5). The paper writes -f_ex,y; with f_ex,y the ground
 * reaction on the foot that makes the leg extend under load. The convention
 * that reproduces the paper's Figures 4-5 drives the filter with +f_ex,y, so
 * that the leg compresses under load. Everywhere else (Eq. 14) f_ex stays the
 * ground reaction on the foot. */
enum {
    LRT_FORCE_PAPER_LITERAL = -1,
    LRT_FORCE_COMPRESS_UNDER_LOAD = 1
};

/* Status bits returned by lrt_impedance_torque() (OR-ed together). */
enum {
    LRT_STATUS_OK = 0,
    LRT_STATUS_TORQUE_SATURATED = 1,   /* a demanded torque exceeded its limit */
    LRT_STATUS_NEAR_SINGULAR = 2,      /* |sin q2| below the guard threshold */
    LRT_STATUS_JOINT_LIMIT = 4,        /* a joint angle outside its configured range */
    LRT_STATUS_NONFINITE_INPUT = 8,    /* NaN/Inf in the joint state or force: zero torque */
    LRT_STATUS_NONFINITE_OUTPUT = 16   /* the law overflowed: zero torque */
};

/* Result of lrt_controller_check(): the first group of fields found invalid.
 * Each field's bounds are the configuration schema's (lrt_bounds.h). */
enum {
    LRT_CONFIG_OK = 0,
    LRT_CONFIG_BAD_LEG = 1,            /* a leg parameter outside its bounds */
    LRT_CONFIG_BAD_GAINS = 2,          /* an impedance gain outside its bounds */
    LRT_CONFIG_BAD_REFERENCE = 3,      /* reference pose outside its bounds or the joint limits */
    LRT_CONFIG_BAD_TORQUE_LIMIT = 4,   /* a torque limit outside its bounds */
    LRT_CONFIG_BAD_JOINT_LIMIT = 5,    /* a joint limit outside its bounds, or joint_min >= joint_max */
    LRT_CONFIG_BAD_SINGULAR_GUARD = 6, /* singular_sin_min outside its bounds */
    LRT_CONFIG_BAD_FORCE_CONVENTION = 7,
    LRT_CONFIG_BAD_SUPERVISOR = 8      /* a supervisor setting outside its bounds (lrt_supervisor.h) */
};

/* Impedance filter parameters of Eq. (9), Table 2 of the paper. Every field is
 * a double (lrt_gains_crc32 reads the struct as an array of them); its schema
 * key is the field's name with the unit appended (k_fy <-> k_fy_npm,
 * lander_rt/cfields.py). Adding a gain: a field here, a key in GainsConfig. */
typedef struct {
    double m_fx;   /* kg */
    double m_fy;   /* kg */
    double b_fx;   /* N s/m */
    double b_fy;   /* N s/m */
    double k_fx;   /* N/m */
    double k_fy;   /* N/m */
} lrt_impedance_gains;

/* Everything the law needs besides the per-tick inputs. */
typedef struct {
    lrt_leg_params leg;              /* the controller's model of the leg */
    lrt_impedance_gains gains;
    double q_ref[2];                 /* rad: reference configuration [q10, q20] of Eq. (10) */
    double torque_limit[2];          /* N m: |tau_i| is clamped to this */
    double joint_min[2];             /* rad: range outside which JOINT_LIMIT is raised */
    double joint_max[2];             /* rad */
    double singular_sin_min;         /* guard threshold on |sin q2|, dimensionless */
    int32_t force_convention;        /* LRT_FORCE_* */
} lrt_controller;

/* Output of one evaluation of the law. */
typedef struct {
    double tau[2];          /* N m: the command, saturated, finite */
    double tau_demand[2];   /* N m: Eq. (14) before saturation (0 on non-finite) */
    double qdd_desired[2];  /* rad/s^2: Eq. (13) */
    uint32_t status;        /* LRT_STATUS_* bits */
} lrt_impedance_output;

/* The one place where the force-sign convention of docs/model.md §5 is applied:
 * the force term driving the vertical filter of Eqs. (9) and (13), N. */
double lrt_filter_drive_force(int32_t force_convention, double f_imp);

/* Validate a controller once, at configure time. Returns LRT_CONFIG_*. */
int32_t lrt_controller_check(const lrt_controller *ctl);

/* 1 if v lies inside [lo, hi], each end closed (1) or open (0), else 0 (NaN: 0): the bound of one
 * field of lrt_bounds.h, as lrt_controller_check() and lrt_supervisor_check() apply it. */
int32_t lrt_within_bounds(double v, double lo, int32_t lo_closed, double hi, int32_t hi_closed);

/* Eq. (13) then Eq. (14): joint torques from the joint state and the measured
 * foot force. Writes *out and returns out->status. */
uint32_t lrt_impedance_torque(const lrt_controller *ctl,
                              const lrt_joint_state *state,
                              const lrt_foot_force *force,
                              lrt_impedance_output *out);

/* The same with the state's sines and cosines given (lrt_leg_trig_eval's of [0, q1, q2]: what
 * lrt_impedance_torque computes first); tools/target_check.py feeds the target's to the host. */
uint32_t lrt_impedance_torque_at(const lrt_controller *ctl, const lrt_leg_trig *trig,
                                 const lrt_joint_state *state,
                                 const lrt_foot_force *force,
                                 lrt_impedance_output *out);

/* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, as zlib's crc32) of len
 * bytes, continuing from crc (0 to start). */
uint32_t lrt_crc32(uint32_t crc, const uint8_t *data, size_t len);

/* The CRC-32 crc continued over one IEEE-754 binary64, little-endian whatever the target's byte
 * order (host and flight computer agree). */
uint32_t lrt_crc32_double(uint32_t crc, double d);

/* The CRC-32 crc continued over every field of lrt_impedance_gains in struct order, each as
 * lrt_crc32_double feeds it (a gain schedule's CRC takes each band's gains so). */
uint32_t lrt_crc32_gains(uint32_t crc, const lrt_impedance_gains *gains);

/* CRC-32 of the gain table: lrt_crc32_gains from 0. Matches `lander-rt export-gains`. */
uint32_t lrt_gains_crc32(const lrt_impedance_gains *gains);

/* CRC-32 of a controller's every field but its gains (lrt_gains_crc32's), in struct order, each as
 * lrt_crc32_double feeds it (force_convention as a double): the leg's model, the reference pose,
 * the torque and joint limits, the singularity guard. Matches `lander-rt export-lander`'s
 * LRT_CONTROLLER_CRC32. */
uint32_t lrt_controller_crc32(const lrt_controller *ctl);

#endif /* LRT_IMPEDANCE_H */
