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

#include "lrt_gains.h"
#include "lrt_impedance.h"
#include "lrt_model.h"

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

int main(void)
{
    test_gain_table_crc();
    test_closed_loop_identity();
    test_guards();
    printf("gains %s: %d passed, %d failed\n", LRT_GAINS_SOURCE, passed, failed);
    return failed == 0 ? 0 : 1;
}
