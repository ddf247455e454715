/*
 * test_core.c -- the C core exercised without Python, built under
 * -fsanitize=address,undefined by `make -C csrc test GAINS_DIR=DIR`, where
 * DIR/lrt_gains.h was written by `lander-rt export-gains`.
 *
 * Checks what a flight integrator relies on: the exported gain table and its
 * CRC, a configured controller, the closed-loop identity of Eqs. (1), (9) and
 * (14), and the guards. Prints one line per failure and a summary.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lrt_codec.h"
#include "lrt_e2e.h"
#include "lrt_gain_schedule.h"
#include "lrt_gains.h"
#include "lrt_impedance.h"
#include "lrt_model.h"
#include "lrt_supervisor.h"
#include "lrt_tripod_lifecycle.h"

static int passed, failed;

#define CHECK(cond)                                                               \
    do {                                                                          \
        if (cond) {                                                               \
            ++passed;                                                             \
        } else {                                                                  \
            ++failed;                                                             \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                         \
    } while (0)

static lrt_controller paper_controller(void)
{
    const lrt_impedance_gains gains = LRT_GAINS_INIT;
    lrt_controller c;
    memset(&c, 0, sizeof c);
    c.leg.body_mass = 30.0;
    c.leg.mass_1 = 10.0;
    c.leg.mass_2 = 5.0;
    c.leg.length_1 = 1.0;
    c.leg.length_2 = 0.5;
    c.leg.inertia_1 = 10.0;
    c.leg.inertia_2 = 10.0;
    c.leg.gravity = 0.001;
    c.gains = gains;
    c.q_ref[0] = c.q_ref[1] = 0.7068583470577035;
    c.torque_limit[0] = c.torque_limit[1] = 1e4;
    c.joint_min[0] = -1.5707963267948966;
    c.joint_max[0] = 1.5707963267948966;
    c.joint_min[1] = 0.0;
    c.joint_max[1] = 2.6179938779914944;
    c.singular_sin_min = 0.05;
    c.force_convention = LRT_FORCE_COMPRESS_UNDER_LOAD;
    return c;
}

/* Solve the 3x3 system m x = b by Cramer's rule (test only). */
static void solve3(const double m[9], const double b[3], double x[3])
{
    int k, i;
    const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
                       + m[2] * (m[3] * m[7] - m[4] * m[6]);
    for (k = 0; k < 3; ++k) {
        double mk[9];
        memcpy(mk, m, sizeof mk);
        for (i = 0; i < 3; ++i) mk[3 * i + k] = b[i];
        x[k] = (mk[0] * (mk[4] * mk[8] - mk[5] * mk[7]) - mk[1] * (mk[3] * mk[8] - mk[5] * mk[6])
                + mk[2] * (mk[3] * mk[7] - mk[4] * mk[6])) / det;
    }
}

static void test_gain_table_crc(void)
{
    const lrt_impedance_gains gains = LRT_GAINS_INIT;
    const uint8_t check[] = "123456789";
    CHECK(lrt_crc32(0u, check, 9) == 0xCBF43926u); /* the CRC-32 catalogue's check value */
    CHECK(lrt_gains_crc32(&gains) == LRT_GAINS_CRC32);
    {
        lrt_impedance_gains corrupted = gains;
        corrupted.k_fy = nextafter(corrupted.k_fy, INFINITY); /* one ulp */
        CHECK(lrt_gains_crc32(&corrupted) != LRT_GAINS_CRC32);
    }
}

static void test_closed_loop_identity(void)
{
    const lrt_controller c = paper_controller();
    const lrt_joint_state s = {{0.62, 0.91}, {0.3, -0.4}};
    const lrt_foot_force f = {350.0, -12.0};
    lrt_impedance_output out;
    lrt_foot_kinematics fk;
    double q[3], dq[3], m[9], cb[3], jt[6], rhs[3], qdd[3], xdd, ydd, res_x, res_y;
    int i;

    CHECK(lrt_controller_check(&c) == LRT_CONFIG_OK);
    CHECK(lrt_impedance_torque(&c, &s, &f, &out) == LRT_STATUS_OK);
    q[0] = 3.0; q[1] = s.q[0]; q[2] = s.q[1];
    dq[0] = -0.4; dq[1] = s.dq[0]; dq[2] = s.dq[1];
    lrt_mass_matrix(&c.leg, q, m);
    lrt_bias_vector(&c.leg, q, dq, cb);
    lrt_contact_jacobian_t(&c.leg, q, jt);
    for (i = 0; i < 3; ++i) {
        CHECK(m[3 * i + (i + 1) % 3] == m[3 * ((i + 1) % 3) + i]); /* symmetric */
        rhs[i] = (i == 0 ? 0.0 : out.tau[i - 1]) + jt[2 * i] * f.f_imp + jt[2 * i + 1] * f.f_f - cb[i];
    }
    solve3(m, rhs, qdd); /* Eq. (1) */
    lrt_foot_kinematics_eval(&c.leg, c.q_ref, &s, &fk);
    xdd = fk.a[0] * qdd[1] + fk.a[1] * qdd[2] + fk.n[0];
    ydd = fk.a[2] * qdd[1] + fk.a[3] * qdd[2] + fk.n[1];
    res_x = c.gains.m_fx * xdd + c.gains.b_fx * fk.dx_rel + c.gains.k_fx * fk.x_rel;
    res_y = c.gains.m_fy * ydd + c.gains.b_fy * fk.dy_rel + c.gains.k_fy * fk.y_rel - f.f_imp;
    CHECK(fabs(res_x) < 1e-8);
    CHECK(fabs(res_y) < 1e-8);
}

static void test_guards(void)
{
    lrt_controller c = paper_controller();
    lrt_impedance_output out;
    const lrt_foot_force f = {500.0, 10.0};
    lrt_joint_state s = {{0.5, 0.0}, {0.1, 0.1}};

    CHECK(lrt_impedance_torque(&c, &s, &f, &out) & LRT_STATUS_NEAR_SINGULAR);
    CHECK(isfinite(out.tau[0]) && isfinite(out.tau[1]));

    s.q[1] = NAN;
    CHECK(lrt_impedance_torque(&c, &s, &f, &out) == LRT_STATUS_NONFINITE_INPUT);
    CHECK(out.tau[0] == 0.0 && out.tau[1] == 0.0);

    s.q[1] = 0.9;
    c.torque_limit[0] = c.torque_limit[1] = 1.0;
    CHECK(lrt_impedance_torque(&c, &s, &f, &out) & LRT_STATUS_TORQUE_SATURATED);
    CHECK(fabs(out.tau[0]) <= 1.0 && fabs(out.tau[1]) <= 1.0);

    c = paper_controller();
    c.gains.m_fy = 0.0;
    CHECK(lrt_controller_check(&c) == LRT_CONFIG_BAD_GAINS);
    c = paper_controller();
    c.singular_sin_min = NAN;
    CHECK(lrt_controller_check(&c) == LRT_CONFIG_BAD_SINGULAR_GUARD);
}

/* One supervisor step with every input fresh, the peer alive, the law's status and the joints at q2. */
static int32_t step(const lrt_supervisor_config *cfg, const lrt_controller *c, lrt_supervisor_state *s,
                    uint32_t status, double q2, uint32_t requests, double tau[2])
{
    const double law[2] = {100.0, -50.0};
    lrt_supervisor_input in;
    int k;
    in.law_evaluated = 1;
    in.status = status;
    in.q[0] = 0.7;
    in.q[1] = q2;
    for (k = 0; k < LRT_INPUT_KINDS; ++k) in.input_age[k] = 0;
    in.peer_alive = 1;
    in.requests = requests;
    return lrt_supervisor_step(cfg, c, s, &in, law, tau);
}

static void test_supervisor(void)
{
    const lrt_controller c = paper_controller();
    const lrt_supervisor_config cfg = {3, 10, 0.08726646259971647, 10, 0, 0};
    lrt_supervisor_config bad = cfg;
    lrt_supervisor_state s;
    lrt_supervisor_input in;
    double tau[2];
    const double law[2] = {100.0, -50.0};
    int i;

    CHECK(lrt_supervisor_check(&cfg) == LRT_CONFIG_OK);
    bad.stale_budget = 0;
    CHECK(lrt_supervisor_check(&bad) == LRT_CONFIG_BAD_SUPERVISOR);

    /* Arming: ten fresh ticks after the request, zero torque before. */
    lrt_supervisor_init(&s, 0);
    for (i = 0; i < 12; ++i) {
        CHECK(step(&cfg, &c, &s, 0u, 0.7, i == 0 ? (uint32_t)LRT_REQUEST_ARM : 0u, tau) ==
              (i >= 9 ? LRT_LIFECYCLE_ACTIVE : LRT_LIFECYCLE_INACTIVE));
        CHECK(i >= 9 ? tau[0] == 100.0 && tau[1] == -50.0 : tau[0] == 0.0 && tau[1] == 0.0);
    }
    /* TORQUE_SATURATED and NEAR_SINGULAR are reported, not latched, by default. */
    CHECK(step(&cfg, &c, &s, LRT_STATUS_TORQUE_SATURATED | LRT_STATUS_NEAR_SINGULAR, 0.7, 0u, tau)
          == LRT_LIFECYCLE_ACTIVE);
    /* A joint beyond its limit by the margin latches FAULT on the hold's tenth tick. */
    for (i = 0; i < 10; ++i) {
        CHECK(step(&cfg, &c, &s, LRT_STATUS_JOINT_LIMIT, 3.2, 0u, tau)
              == (i == 9 ? LRT_LIFECYCLE_FAULT : LRT_LIFECYCLE_ACTIVE));
    }
    CHECK(s.fault == LRT_FAULT_JOINT_LIMIT && tau[0] == 0.0 && tau[1] == 0.0);
    /* Latched until a reset; then INACTIVE, and arming is needed again. */
    CHECK(step(&cfg, &c, &s, 0u, 0.7, 0u, tau) == LRT_LIFECYCLE_FAULT);
    CHECK(step(&cfg, &c, &s, 0u, 0.7, LRT_REQUEST_RESET, tau) == LRT_LIFECYCLE_INACTIVE && !s.arm_requested);

    /* A non-finite input or output latches at once. */
    lrt_supervisor_init(&s, 1);
    for (i = 0; i < 10; ++i) step(&cfg, &c, &s, 0u, 0.7, 0u, tau);
    CHECK(s.lifecycle == LRT_LIFECYCLE_ACTIVE);
    CHECK(step(&cfg, &c, &s, LRT_STATUS_NONFINITE_OUTPUT, 0.7, 0u, tau) == LRT_LIFECYCLE_FAULT);
    CHECK(s.fault == LRT_FAULT_NONFINITE);

    /* An input older than the stale budget, and a silent peer. */
    lrt_supervisor_init(&s, 1);
    for (i = 0; i < 10; ++i) step(&cfg, &c, &s, 0u, 0.7, 0u, tau);
    in.law_evaluated = 1;
    in.status = 0u;
    in.q[0] = in.q[1] = 0.7;
    in.input_age[0] = in.input_age[1] = 0;
    in.input_age[2] = 4;
    in.peer_alive = 1;
    in.requests = 0u;
    CHECK(lrt_supervisor_step(&cfg, &c, &s, &in, law, tau) == LRT_LIFECYCLE_FAULT);
    CHECK(s.fault == LRT_FAULT_STALE_INPUT && tau[0] == 0.0);
    lrt_supervisor_init(&s, 1);
    in.input_age[2] = 0;
    in.peer_alive = 0;
    CHECK(lrt_supervisor_step(&cfg, &c, &s, &in, law, tau) == LRT_LIFECYCLE_FAULT);
    CHECK(s.fault == LRT_FAULT_PEER_TIMEOUT);

    /* Configured to latch, saturation faults at once. */
    bad = cfg;
    bad.latch_torque_saturated = 1;
    lrt_supervisor_init(&s, 1);
    for (i = 0; i < 10; ++i) step(&bad, &c, &s, 0u, 0.7, 0u, tau);
    CHECK(step(&bad, &c, &s, LRT_STATUS_TORQUE_SATURATED, 0.7, 0u, tau) == LRT_LIFECYCLE_FAULT);
    CHECK(s.fault == LRT_FAULT_TORQUE_SATURATED);
}

/* Three legs' inputs: every input fresh, the peer alive; leg `stale` (or none, -1) with its
 * force sensor `age` ticks old. */
static void tripod_inputs(lrt_supervisor_input in[3], int stale, int32_t age)
{
    int i, k;
    for (i = 0; i < 3; ++i) {
        in[i].law_evaluated = 1;
        in[i].status = 0u;
        in[i].q[0] = in[i].q[1] = 0.7;
        for (k = 0; k < LRT_INPUT_KINDS; ++k) in[i].input_age[k] = 0;
        in[i].peer_alive = 1;
        in[i].requests = 0u;
    }
    if (stale >= 0) in[stale].input_age[LRT_INPUT_FOOT_FORCE] = age;
}

static int all_zero(const double tau[], int from, int to)
{
    int i;
    for (i = from; i < to; ++i) {
        if (tau[i] != 0.0) return 0;
    }
    return 1;
}

static void test_tripod_lifecycle(void)
{
    const lrt_controller c = paper_controller();
    const lrt_supervisor_config leg = {3, 10, 0.08726646259971647, 10, 0, 0};
    lrt_tripod_lifecycle_config cfg = {LRT_LEG_FAULT_ISOLATE};
    const lrt_tripod_lifecycle_config bad = {7};
    lrt_tripod_lifecycle_state s;
    lrt_supervisor_input in[3];
    const double law[6] = {10.0, -5.0, 20.0, -6.0, 30.0, -7.0};
    double tau[6];
    int i;

    CHECK(lrt_tripod_lifecycle_check(&cfg) == LRT_CONFIG_OK);
    CHECK(lrt_tripod_lifecycle_check(&bad) == LRT_CONFIG_BAD_SUPERVISOR);

    /* The legs arm together: leg 2's force sensor has no sample for its first 5 ticks, so no leg
     * arms before leg 2 has been alive for arm_fresh ticks; then all three at once. */
    lrt_tripod_lifecycle_init(&s, 0);
    for (i = 0; i < 20; ++i) {
        int32_t lifecycle;
        tripod_inputs(in, i < 5 ? 2 : -1, -1);
        lifecycle = lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, i == 0 ? (uint32_t)LRT_REQUEST_ARM : 0u, law, tau);
        CHECK(lifecycle == (i >= 14 ? LRT_LIFECYCLE_ACTIVE : LRT_LIFECYCLE_INACTIVE));
        CHECK(i >= 14 ? tau[0] == 10.0 && tau[3] == -6.0 && tau[4] == 30.0 : all_zero(tau, 0, 6));
    }
    /* Arming on jittery inputs (a sample 0 to 3 ticks old, the budget: three asynchronous buses)
     * takes effect on the tenth tick after the request all the same: bounded, in ticks. */
    {
        lrt_tripod_lifecycle_state j;
        int k;
        lrt_tripod_lifecycle_init(&j, 0);
        for (i = 0; i < 12; ++i) {
            tripod_inputs(in, -1, 0);
            for (k = 0; k < 9; ++k) in[k / 3].input_age[k % 3] = (int32_t)((i * 7 + k * 5) % 4);
            CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &j, in, i == 0 ? (uint32_t)LRT_REQUEST_ARM : 0u, law,
                                            tau) == (i >= 9 ? LRT_LIFECYCLE_ACTIVE : LRT_LIFECYCLE_INACTIVE));
        }
    }
    /* isolate: leg 1's force sensor stale beyond the budget faults leg 1 alone; DEGRADED. */
    tripod_inputs(in, 1, 4);
    CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, 0u, law, tau) == LRT_LIFECYCLE_DEGRADED);
    CHECK(s.leg[1].fault == LRT_FAULT_STALE_INPUT && all_zero(tau, 2, 4) && tau[0] == 10.0 && tau[5] == -7.0);
    tripod_inputs(in, -1, 0);
    CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, 0u, law, tau) == LRT_LIFECYCLE_DEGRADED);
    CHECK(all_zero(tau, 2, 4) && tau[4] == 30.0);
    /* A reset brings leg 1 back INACTIVE; a new ARM arms it beside the two still ACTIVE. */
    CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, LRT_REQUEST_RESET, law, tau) == LRT_LIFECYCLE_DEGRADED);
    CHECK(s.leg[1].lifecycle == LRT_LIFECYCLE_INACTIVE && s.leg[0].lifecycle == LRT_LIFECYCLE_ACTIVE);
    for (i = 0; i < 11; ++i) lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, i == 0 ? (uint32_t)LRT_REQUEST_ARM : 0u, law, tau);
    CHECK(s.lifecycle == LRT_LIFECYCLE_ACTIVE && tau[2] == 20.0);

    /* all: one leg's fault zeroes every leg from that tick, latched (the others disarmed) until a reset. */
    cfg.leg_fault_policy = LRT_LEG_FAULT_ALL;
    lrt_tripod_lifecycle_init(&s, 1);
    tripod_inputs(in, -1, 0);
    for (i = 0; i < 10; ++i) lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, 0u, law, tau);
    CHECK(s.lifecycle == LRT_LIFECYCLE_ACTIVE);
    tripod_inputs(in, 0, 4);
    CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, 0u, law, tau) == LRT_LIFECYCLE_FAULT && all_zero(tau, 0, 6));
    tripod_inputs(in, -1, 0);
    for (i = 0; i < 20; ++i) {
        CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, i == 5 ? (uint32_t)LRT_REQUEST_ARM : 0u, law, tau)
              == LRT_LIFECYCLE_FAULT);
        CHECK(all_zero(tau, 0, 6));
    }
    CHECK(s.leg[1].lifecycle == LRT_LIFECYCLE_INACTIVE && s.leg[2].lifecycle == LRT_LIFECYCLE_INACTIVE);
    CHECK(lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, LRT_REQUEST_RESET, law, tau) == LRT_LIFECYCLE_INACTIVE);
    for (i = 0; i < 10; ++i) lrt_tripod_lifecycle_step(&cfg, &leg, &c, &s, in, i == 0 ? (uint32_t)LRT_REQUEST_ARM : 0u, law, tau);
    CHECK(s.lifecycle == LRT_LIFECYCLE_ACTIVE && tau[1] == -5.0);
}

/* Three bands: [-1.5, -0.9) fast, [-0.9, -0.5) medium, [-0.5, -0.1) slow; default medium. */
static lrt_gain_schedule three_bands(void)
{
    const lrt_impedance_gains gains = LRT_GAINS_INIT;
    lrt_gain_schedule s;
    int32_t i;
    memset(&s, 0, sizeof s);
    s.n_bands = 3;
    s.edge[0] = -1.5;
    s.edge[1] = -0.9;
    s.edge[2] = -0.5;
    s.edge[3] = -0.1;
    for (i = 0; i < 3; ++i) {
        s.gains[i] = gains;
        s.gains[i].k_fy = 10.0 * (double)(i + 1);
    }
    s.default_band = 1;
    s.touchdown_force = 0.05;
    s.touchdown_ticks = 3;
    s.reselect_airborne_ticks = 100;
    return s;
}

static int32_t step_n(const lrt_gain_schedule *s, lrt_schedule_state *st, int n, double f, int32_t valid,
                      double v)
{
    const lrt_nav_estimate fresh = {valid, 1, v}, held = {valid, 0, v};
    int32_t band = st->band;
    int k;
    for (k = 0; k < n; ++k) band = lrt_schedule_step(s, st, f, k == 0 ? &fresh : &held);
    return band;
}

static void test_gain_schedule(void)
{
    const lrt_controller c = paper_controller();
    lrt_gain_schedule s = three_bands();
    lrt_schedule_state st;
    int32_t out = -1;
    const lrt_nav_estimate none = {0, 0, 0.0};

    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_OK);
    /* The band of a velocity: each edge belongs to the band above it; outside, the nearest. */
    CHECK(lrt_schedule_band(&s, -1.2, &out) == 0 && out == 0);
    CHECK(lrt_schedule_band(&s, -0.9, &out) == 1 && out == 0);
    CHECK(lrt_schedule_band(&s, -0.5, &out) == 2 && out == 0);
    CHECK(lrt_schedule_band(&s, -3.0, &out) == 0 && out == 1);
    CHECK(lrt_schedule_band(&s, -0.1, &out) == 2 && out == 1);
    CHECK(lrt_schedule_band(&s, 0.2, &out) == 2 && out == 1);
    CHECK(lrt_schedule_band(&s, NAN, &out) == 1 && out == 1);

    /* No estimate: the default band. A fresh estimate in flight selects its band at once. */
    lrt_schedule_init(&s, &st);
    CHECK(lrt_schedule_step(&s, &st, 0.0, &none) == 1 && (st.flags & LRT_SCHEDULE_NO_ESTIMATE));
    CHECK(step_n(&s, &st, 5, 0.0, 1, -1.2) == 0 && st.switches == 1u);
    CHECK(step_n(&s, &st, 5, 0.0, 1, -3.0) == 0 && st.out_of_table == 1u && (st.flags & LRT_SCHEDULE_OUT_OF_TABLE));

    /* Frozen from the first tick above the threshold: a request during the debounce is refused. */
    CHECK(step_n(&s, &st, 1, 2.0, 1, -0.3) == 0 && st.refused == 1u && (st.flags & LRT_SCHEDULE_FROZEN));
    CHECK(!st.latched);
    CHECK(step_n(&s, &st, 2, 2.0, 1, -0.3) == 0 && st.latched && st.refused == 2u);
    /* Latched: a short flight (a bounce under 100 ticks), then at rest, never switches. */
    CHECK(step_n(&s, &st, 50, 0.0, 1, -0.3) == 0 && st.latched && st.refused == 3u);
    CHECK(step_n(&s, &st, 10, 2.0, 1, -0.3) == 0);
    /* At rest the force reads below the threshold (a small weight) and the estimate near zero:
     * outside the table, so the latch stays however long. */
    CHECK(step_n(&s, &st, 500, 0.01, 1, 0.0) == 0 && st.latched);
    /* A long flight with a fresh estimate inside the table re-selects. */
    CHECK(step_n(&s, &st, 10, 2.0, 0, 0.0) == 0);
    CHECK(step_n(&s, &st, 99, 0.0, 1, -0.7) == 0 && st.latched);
    CHECK(step_n(&s, &st, 1, 0.0, 1, -0.7) == 1 && !st.latched && st.switches == 2u);
    /* A non-finite force counts as contact: frozen. */
    CHECK(step_n(&s, &st, 1, NAN, 1, -1.2) == 1 && (st.flags & LRT_SCHEDULE_FROZEN));

    /* The check names each kind of problem. */
    s = three_bands();
    s.n_bands = 0;
    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_BAD_BANDS);
    s = three_bands();
    s.edge[2] = -0.95;
    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_BAD_EDGES);
    s = three_bands();
    s.gains[2].k_fy = -1.0;
    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_BAD_GAINS);
    s = three_bands();
    s.default_band = 3;
    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_BAD_DEFAULT);
    s = three_bands();
    s.touchdown_ticks = 0;
    CHECK(lrt_schedule_check(&s, &c) == LRT_SCHEDULE_BAD_LATCH);
    /* The CRC covers the used fields only, and each of them. */
    s = three_bands();
    {
        const uint32_t crc = lrt_schedule_crc32(&s);
        s.edge[5] = 42.0;
        s.gains[6].k_fx = 1.0;
        CHECK(lrt_schedule_crc32(&s) == crc);
        s.gains[2].k_fy += 1e-9;
        CHECK(lrt_schedule_crc32(&s) != crc);
    }
}

/* E2E Profile 1: the CRC-8's catalogue check value, a frame that protects and checks, the alive
 * counter's window, replay and resynchronisation (tests/unit/test_protocol.py checks the same C
 * against the autosar-e2e package through Python). */
static void test_e2e(void)
{
    const uint8_t check[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    uint8_t frame[8] = {0u, 3u, 0x12u, 0x34u, 0x56u, 0x78u, 0x9Au, 0xBCu};
    lrt_e2e_counter_check c;
    const uint8_t start = lrt_e2e_epoch_start(lrt_e2e_data_id_start(0x101u), 7u);
    CHECK(lrt_e2e_crc8(check, 9u, 0xFFu, 1) == 0x4Bu);   /* SAE J1850 (AUTOSAR CRC8) check value */
    frame[0] = lrt_e2e_p01_crc(frame, 8u, start);
    CHECK(lrt_e2e_p01_crc(frame, 8u, start) == frame[0]);
    frame[5] ^= 0x01u;
    CHECK(lrt_e2e_p01_crc(frame, 8u, start) != frame[0]);   /* one bit flipped: caught */
    CHECK(lrt_e2e_counter_init(&c, 0) == -1 && lrt_e2e_counter_init(&c, 15) == -1);
    CHECK(lrt_e2e_counter_init(&c, 4) == 0);
    CHECK(lrt_e2e_counter_accept(&c, 15) == LRT_E2E_COUNTER && c.last == -1);
    CHECK(lrt_e2e_counter_accept(&c, 13) == LRT_E2E_ACCEPTED);
    CHECK(lrt_e2e_counter_accept(&c, 13) == LRT_E2E_REPEATED);
    CHECK(lrt_e2e_counter_accept(&c, 2) == LRT_E2E_ACCEPTED && c.lost == 3u);   /* 13 -> 2: a jump of 4 */
    CHECK(lrt_e2e_counter_accept(&c, 9) == LRT_E2E_SEQUENCE && c.last == 2);   /* beyond: the reference stays */
    CHECK(lrt_e2e_counter_accept(&c, 3) == LRT_E2E_ACCEPTED);                   /* the sender's next */
    CHECK(lrt_e2e_counter_accept(&c, 11) == LRT_E2E_SEQUENCE);
    CHECK(lrt_e2e_counter_accept(&c, 12) == LRT_E2E_ACCEPTED && c.resyncs == 1u);   /* follows the candidate */
    lrt_e2e_counter_reset(&c);
    CHECK(lrt_e2e_counter_accept(&c, 5) == LRT_E2E_ACCEPTED && c.last == 5);
}

/* The codec: a TorqueCommand-like frame (two 24-bit signed torques at 0.002 N m, a flag) round trip,
 * its rounding half to even, its range and CRC refusals (tests/unit/test_protocol.py checks the same
 * C against the DBC's rule on every message through Python). */
static void test_codec(void)
{
    lrt_message m;
    uint8_t frame[8];
    double out[3];
    int32_t bad, counter;
    const uint8_t start = lrt_e2e_data_id_start(0x100u);
    const double values[3] = {100.0015, -200.0035, 1.0};   /* between steps of 0.002 N m */
    const double beyond[3] = {20000.0, 0.0, 0.0};
    (void)memset(&m, 0, sizeof m);
    m.frame_id = 0x100u;
    m.length = 8;
    m.n_signals = 3;
    m.signal[0] = (lrt_signal){16, 24, 1, 0.002, 0.0, -16000.0, 16000.0};
    m.signal[1] = (lrt_signal){40, 24, 1, 0.002, 0.0, -16000.0, 16000.0};
    m.signal[2] = (lrt_signal){12, 1, 0, 1.0, 0.0, 0.0, 1.0};
    CHECK(lrt_codec_encode(&m, values, 17, start, frame, &bad) == LRT_CODEC_OK && bad == -1);
    CHECK((frame[1] & 0x0Fu) == 2u && (frame[1] & 0x10u) != 0u);   /* 17 mod 15; the flag at bit 12 */
    CHECK(lrt_codec_decode(&m, frame, 8u, start, out, &counter, &bad) == LRT_CODEC_OK && counter == 2);
    CHECK(out[0] == 50001.0 * 0.002 && out[1] == -100002.0 * 0.002 && out[2] == 1.0);   /* the nearest steps */
    CHECK(lrt_codec_encode(&m, beyond, 0, start, frame, &bad) == LRT_CODEC_RANGE && bad == 0);
    CHECK(lrt_codec_decode(&m, frame, 7u, start, out, &counter, &bad) == LRT_CODEC_LENGTH);
    frame[3] ^= 0x40u;
    CHECK(lrt_codec_decode(&m, frame, 8u, start, out, &counter, &bad) == LRT_CODEC_CRC);
}

int main(void)
{
    test_gain_table_crc();
    test_closed_loop_identity();
    test_guards();
    test_supervisor();
    test_tripod_lifecycle();
    test_gain_schedule();
    test_e2e();
    test_codec();
    printf("gains %s: %d passed, %d failed\n", LRT_GAINS_SOURCE, passed, failed);
    return failed == 0 ? 0 : 1;
}
