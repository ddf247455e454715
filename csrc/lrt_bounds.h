/*
 * lrt_bounds.h -- the configuration schema's bounds of every checked field of
 * lrt_controller and lrt_supervisor_config, for lrt_controller_check() and
 * lrt_supervisor_check(). GENERATED from lander_rt/config.py by
 * `python -m lander_rt.c_headers csrc/lrt_bounds.h`: do not edit, regenerate
 * (tests/unit/test_cfields.py fails while it is stale).
 *
 * X(field, check, low, low closed, high, high closed): the field lies in [low, high],
 * each end closed (1) or open (0), or lrt_controller_check returns check. The rules
 * between fields (joint_min < joint_max, q_ref inside the joint limits) are in the C.
 */
#ifndef LRT_BOUNDS_H
#define LRT_BOUNDS_H

#define LRT_CONTROLLER_BOUNDS(X) \
    X(leg.body_mass, LRT_CONFIG_BAD_LEG, 0.001, 1, 1000000.0, 1) /* kg: leg.body_mass_kg */ \
    X(leg.mass_1, LRT_CONFIG_BAD_LEG, 0.001, 1, 100000.0, 1) /* kg: leg.hip_segment.mass_kg */ \
    X(leg.length_1, LRT_CONFIG_BAD_LEG, 0.001, 1, 100.0, 1) /* m: leg.hip_segment.length_m */ \
    X(leg.inertia_1, LRT_CONFIG_BAD_LEG, 0.0, 1, 1000000.0, 1) /* kg m^2: leg.hip_segment.inertia_kgm2 */ \
    X(leg.mass_2, LRT_CONFIG_BAD_LEG, 0.001, 1, 100000.0, 1) /* kg: leg.knee_segment.mass_kg */ \
    X(leg.length_2, LRT_CONFIG_BAD_LEG, 0.001, 1, 100.0, 1) /* m: leg.knee_segment.length_m */ \
    X(leg.inertia_2, LRT_CONFIG_BAD_LEG, 0.0, 1, 1000000.0, 1) /* kg m^2: leg.knee_segment.inertia_kgm2 */ \
    X(leg.gravity, LRT_CONFIG_BAD_LEG, 0.0, 1, 100.0, 1) /* m/s^2: leg.gravity_mps2 */ \
    X(gains.m_fx, LRT_CONFIG_BAD_GAINS, 0.001, 1, 1000000.0, 1) /* kg: m_fx_kg */ \
    X(gains.m_fy, LRT_CONFIG_BAD_GAINS, 0.001, 1, 1000000.0, 1) /* kg: m_fy_kg */ \
    X(gains.b_fx, LRT_CONFIG_BAD_GAINS, 0.0, 1, 100000000.0, 1) /* N s/m: b_fx_nspm */ \
    X(gains.b_fy, LRT_CONFIG_BAD_GAINS, 0.0, 1, 100000000.0, 1) /* N s/m: b_fy_nspm */ \
    X(gains.k_fx, LRT_CONFIG_BAD_GAINS, 0.0, 1, 1000000000.0, 1) /* N/m: k_fx_npm */ \
    X(gains.k_fy, LRT_CONFIG_BAD_GAINS, 0.0, 1, 1000000000.0, 1) /* N/m: k_fy_npm */ \
    X(q_ref[0], LRT_CONFIG_BAD_REFERENCE, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: controller.reference_pose.hip_rad */ \
    X(q_ref[1], LRT_CONFIG_BAD_REFERENCE, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: controller.reference_pose.knee_rad */ \
    X(torque_limit[0], LRT_CONFIG_BAD_TORQUE_LIMIT, 0.001, 1, 1000000.0, 1) /* N m: torque_limits.hip_nm */ \
    X(torque_limit[1], LRT_CONFIG_BAD_TORQUE_LIMIT, 0.001, 1, 1000000.0, 1) /* N m: torque_limits.knee_nm */ \
    X(joint_min[0], LRT_CONFIG_BAD_JOINT_LIMIT, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: joint_limits.hip_min_rad */ \
    X(joint_min[1], LRT_CONFIG_BAD_JOINT_LIMIT, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: joint_limits.knee_min_rad */ \
    X(joint_max[0], LRT_CONFIG_BAD_JOINT_LIMIT, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: joint_limits.hip_max_rad */ \
    X(joint_max[1], LRT_CONFIG_BAD_JOINT_LIMIT, -3.141592653589793, 1, 3.141592653589793, 1) /* rad: joint_limits.knee_max_rad */ \
    X(singular_sin_min, LRT_CONFIG_BAD_SINGULAR_GUARD, 0.001, 1, 0.5, 1) /* 1: controller.singular_sin_min */ \

#define LRT_SUPERVISOR_BOUNDS(X) \
    X(stale_budget, LRT_CONFIG_BAD_SUPERVISOR, 1.0, 1, 13.0, 1) /* tick: supervisor.stale_budget_ticks */ \
    X(arm_fresh, LRT_CONFIG_BAD_SUPERVISOR, 1.0, 1, 100000.0, 1) /* tick: supervisor.arm_fresh_ticks */ \
    X(joint_limit_margin, LRT_CONFIG_BAD_SUPERVISOR, 0.0, 1, 1.0, 1) /* rad: supervisor.joint_limit_margin_rad */ \
    X(joint_limit_hold, LRT_CONFIG_BAD_SUPERVISOR, 1.0, 1, 100000.0, 1) /* tick: supervisor.joint_limit_hold_ticks */ \
    X(latch_torque_saturated, LRT_CONFIG_BAD_SUPERVISOR, 0.0, 1, 1.0, 1) /* flag: supervisor.latch_torque_saturated */ \
    X(latch_near_singular, LRT_CONFIG_BAD_SUPERVISOR, 0.0, 1, 1.0, 1) /* flag: supervisor.latch_near_singular */ \

#endif /* LRT_BOUNDS_H */
