/* The core on the target against the host: the law of Eqs. (9)-(14) on every input of a file, as the
 * flight computer computes it. Semihosted file I/O (newlib's rdimon): argv[1] is the input, argv[2]
 * the output.
 *
 * Input: "LRTCHK1\n", uint32 sizeof(lrt_controller), that controller's bytes (as the host's
 * lander_rt.core.Controller.struct_bytes() gives them), uint32 n, then n records of six doubles:
 * q1, q2 (rad), dq1, dq2 (rad/s), f_imp, f_f (N). Output: "LRTOUT1\n", uint32 n, then per record
 * tau[2], tau_demand[2], qdd_desired[2], the sines and cosines the law used (s1, c1, s2, c2, s12,
 * c12: the target's libm's, for the host to tell libm from arithmetic), doubles, and status and the
 * SysTick counts the call took (uint32): 104 bytes, no padding left to chance. "LRTSUP1\n" instead: the supervisor stepped
 * through a sequence (check_supervisor); "LRTSCH1\n" the gain schedule, "LRTTRI1\n" the tripod's lifecycle,
 * "LRTLOP1\n" the flight loop with its tick overruns (flight_loop), "LRTE2E1\n" E2E Profile 1 (check_e2e),
 * "LRTCOD1\n" the frame codec (check_codec). Exit status 0, or 1 with a line on stderr. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "lrt_codec.h"
#include "lrt_e2e.h"
#include "lrt_gain_schedule.h"
#include "lrt_impedance.h"
#include "lrt_supervisor.h"
#include "lrt_tripod_lifecycle.h"

int main(int argc, char **argv);

static int fail(const char *what)
{
    (void)fprintf(stderr, "core_check: %s\n", what);
    return 1;
}

static int read_exact(FILE *f, void *buf, size_t n)
{
    return fread(buf, 1, n, f) == n;
}

/* A sequence check's request bits of its own (not the core's): start the lifecycle again, armed. */
#define RESTART 8u
#define RESTART_ARMED 16u
#define CORE_REQUESTS 7u

/* One tick of a lifecycle check out: what the step returned, 0 (int32), the commands, the state. */
static int write_step(FILE *out, int32_t returned, const double *tau, size_t tau_bytes, const void *state,
                      size_t state_bytes)
{
    const int32_t head[2] = {returned, 0};
    if (fwrite(head, sizeof head, 1, out) != 1 || fwrite(tau, tau_bytes, 1, out) != 1
        || fwrite(state, state_bytes, 1, out) != 1) {
        return fail("cannot write the output");
    }
    return 0;
}

/* SysTick, counting down the processor clock (25 MHz on QEMU's MPS2): under QEMU's -icount shift=0
 * one instruction is one nanosecond of virtual time, so one count is 40 instructions. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static void systick_start(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u;   /* enabled, the processor clock, no interrupt */
}

static uint32_t systick_since(uint32_t before)
{
    return (before - SYST_CVR) & 0x00FFFFFFu;
}

/* The stack a call takes, by painting: the words below the stack pointer filled with a pattern
 * before the call, the deepest one changed found after it (the calls of the first PAINTED_CALLS
 * inputs; PAINT_BYTES is far beyond the compiler's worst case for the law). */
#define PAINT_BYTES 4096u
#define PAINTED_CALLS 2000u
#define PAINT 0xA5C3E1F7u

static uint32_t *stack_pointer(void)
{
    uint32_t *sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

static uint32_t law_stack_bytes(const lrt_controller *ctl, const lrt_joint_state *state, const lrt_foot_force *force,
                                lrt_impedance_output *result)
{
    volatile uint32_t *const top = stack_pointer();  /* the callee's frames go below (no interrupt is enabled) */
    const uint32_t words = PAINT_BYTES / 4u;
    uint32_t k;
    for (k = 1; k <= words; ++k) top[-(int32_t)k] = PAINT;
    (void)lrt_impedance_torque(ctl, state, force, result);
    for (k = words; k >= 1u; --k) {
        if (top[-(int32_t)k] != PAINT) return 4u * k;
    }
    return 0u;
}

/* A record's six doubles as the law's inputs: q1, q2 (rad), dq1, dq2 (rad/s), f_imp, f_f (N). */
static void law_inputs(const double x[6], lrt_joint_state *state, lrt_foot_force *force)
{
    state->q[0] = x[0];
    state->q[1] = x[1];
    state->dq[0] = x[2];
    state->dq[1] = x[3];
    force->f_imp = x[4];
    force->f_f = x[5];
}

/* The law on n inputs (the "LRTCHK1" file's records); each record's last word: the SysTick counts
 * the call took. After the records: the deepest stack a call of the law took (uint32, bytes), by
 * painting, over the first PAINTED_CALLS inputs. */
static int check_law(FILE *in, FILE *out, const lrt_controller *ctl, uint32_t n)
{
    uint32_t i, stack_bytes = 0u;
    for (i = 0; i < n; ++i) {
        double x[6], record[12];
        double q[3];
        lrt_leg_trig trig;
        uint32_t tail[2];
        lrt_joint_state state;
        lrt_foot_force force;
        lrt_impedance_output result;
        if (!read_exact(in, x, sizeof x)) return fail("a short input");
        law_inputs(x, &state, &force);
        if (i < PAINTED_CALLS) {
            const uint32_t used = law_stack_bytes(ctl, &state, &force, &result);
            if (used > stack_bytes) stack_bytes = used;
        }
        {
            const uint32_t before = SYST_CVR;
            tail[0] = lrt_impedance_torque(ctl, &state, &force, &result);
            tail[1] = systick_since(before);
        }
        q[0] = 0.0;
        q[1] = x[0];
        q[2] = x[1];
        lrt_leg_trig_eval(q, &trig);
        record[0] = result.tau[0];
        record[1] = result.tau[1];
        record[2] = result.tau_demand[0];
        record[3] = result.tau_demand[1];
        record[4] = result.qdd_desired[0];
        record[5] = result.qdd_desired[1];
        record[6] = trig.s1;
        record[7] = trig.c1;
        record[8] = trig.s2;
        record[9] = trig.c2;
        record[10] = trig.s12;
        record[11] = trig.c12;
        if (fwrite(record, sizeof record, 1, out) != 1 || fwrite(tail, sizeof tail, 1, out) != 1) {
            return fail("cannot write the output");
        }
    }
    if (fwrite(&stack_bytes, sizeof stack_bytes, 1, out) != 1) return fail("cannot write the output");
    return 0;
}

/* The supervisor stepped through n ticks (the "LRTSUP1" file: after the controller, the
 * lrt_supervisor_config's bytes, then n records of an lrt_supervisor_input and the law's two
 * torques, zero-padded as the host wrote them). Per tick out: the lifecycle returned, 0 (int32),
 * tau_out[2] (doubles), then the lrt_supervisor_state's bytes. A reset (requests bit 8, no request
 * of the core's) starts the lifecycle again, armed or not (bit 16). */
static int check_supervisor(FILE *in, FILE *out, const lrt_controller *ctl, uint32_t n)
{
    lrt_supervisor_config cfg;
    lrt_supervisor_state st;
    uint32_t i;
    if (!read_exact(in, &cfg, sizeof cfg)) return fail("a short input");
    (void)memset(&st, 0, sizeof st);
    lrt_supervisor_init(&st, 0);
    for (i = 0; i < n; ++i) {
        lrt_supervisor_input sin_;
        double tau_law[2], tau_out[2];
        int32_t lifecycle;
        if (!read_exact(in, &sin_, sizeof sin_) || !read_exact(in, tau_law, sizeof tau_law)) {
            return fail("a short input");
        }
        if ((sin_.requests & RESTART) != 0u) {
            (void)memset(&st, 0, sizeof st);
            lrt_supervisor_init(&st, (sin_.requests & RESTART_ARMED) != 0u ? 1 : 0);
        }
        sin_.requests &= CORE_REQUESTS;
        lifecycle = lrt_supervisor_step(&cfg, ctl, &st, &sin_, tau_law, tau_out);
        if (write_step(out, lifecycle, tau_out, sizeof tau_out, &st, sizeof st) != 0) return 1;
    }
    return 0;
}

/* The tripod's lifecycle stepped through n ticks (the "LRTTRI1" file: after the controller, the
 * lrt_tripod_lifecycle_config's and the legs' lrt_supervisor_config's bytes, then per tick each
 * leg's lrt_supervisor_input and law torques as check_supervisor reads them; leg 0's requests are
 * the lander's, with the restart bits of check_supervisor). Per tick out: the lander's lifecycle,
 * 0 (int32), tau_out[6] (doubles), the lrt_tripod_lifecycle_state's bytes. */
static int check_tripod_lifecycle(FILE *in, FILE *out, const lrt_controller *ctl, uint32_t n)
{
    lrt_tripod_lifecycle_config cfg;
    lrt_supervisor_config leg_cfg;
    lrt_tripod_lifecycle_state st;
    uint32_t i;
    if (!read_exact(in, &cfg, sizeof cfg) || !read_exact(in, &leg_cfg, sizeof leg_cfg)) return fail("a short input");
    (void)memset(&st, 0, sizeof st);
    lrt_tripod_lifecycle_init(&st, 0);
    for (i = 0; i < n; ++i) {
        lrt_supervisor_input legs[LRT_TRIPOD_LEGS];
        double tau_law[2 * LRT_TRIPOD_LEGS], tau_out[2 * LRT_TRIPOD_LEGS];
        int32_t lifecycle;
        uint32_t requests;
        int k;
        for (k = 0; k < LRT_TRIPOD_LEGS; ++k) {
            if (!read_exact(in, &legs[k], sizeof legs[k]) || !read_exact(in, &tau_law[2 * k], 2 * sizeof(double))) {
                return fail("a short input");
            }
        }
        requests = legs[0].requests;
        if ((requests & RESTART) != 0u) {
            (void)memset(&st, 0, sizeof st);
            lrt_tripod_lifecycle_init(&st, (requests & RESTART_ARMED) != 0u ? 1 : 0);
        }
        lifecycle = lrt_tripod_lifecycle_step(&cfg, &leg_cfg, ctl, &st, legs, requests & CORE_REQUESTS, tau_law,
                                              tau_out);
        if (write_step(out, lifecycle, tau_out, sizeof tau_out, &st, sizeof st) != 0) return 1;
    }
    return 0;
}

/* The gain schedule stepped through n ticks (the "LRTSCH1" file: after the controller, the
 * lrt_gain_schedule's, the lrt_supervisor_config's and the lrt_tripod_lifecycle_config's bytes, then n
 * records of the sensed normal force (double) and an lrt_nav_estimate). Out first: the CRC-32s a
 * flight build checks on board (lrt_gains_crc32 of the controller's gains, lrt_schedule_crc32,
 * lrt_controller_crc32, lrt_supervisor_config_crc32, lrt_tripod_lifecycle_config_crc32), then per
 * tick the band returned, 0 (int32) and the lrt_schedule_state's bytes. */
static int check_schedule(FILE *in, FILE *out, const lrt_controller *ctl, uint32_t n)
{
    lrt_gain_schedule sched;
    lrt_schedule_state st;
    lrt_supervisor_config sup;
    lrt_tripod_lifecycle_config life;
    uint32_t crcs[5], i;
    if (!read_exact(in, &sched, sizeof sched) || !read_exact(in, &sup, sizeof sup) || !read_exact(in, &life, sizeof life)) {
        return fail("a short input");
    }
    crcs[0] = lrt_gains_crc32(&ctl->gains);
    crcs[1] = lrt_schedule_crc32(&sched);
    crcs[2] = lrt_controller_crc32(ctl);
    crcs[3] = lrt_supervisor_config_crc32(&sup);
    crcs[4] = lrt_tripod_lifecycle_config_crc32(&life);
    if (fwrite(crcs, sizeof crcs, 1, out) != 1) return fail("cannot write the output");
    (void)memset(&st, 0, sizeof st);
    lrt_schedule_init(&sched, &st);
    for (i = 0; i < n; ++i) {
        double f_normal;
        lrt_nav_estimate nav;
        int32_t head[2];
        if (!read_exact(in, &f_normal, sizeof f_normal) || !read_exact(in, &nav, sizeof nav)) {
            return fail("a short input");
        }
        head[0] = lrt_schedule_step(&sched, &st, f_normal, &nav);
        head[1] = 0;
        if (fwrite(head, sizeof head, 1, out) != 1 || fwrite(&st, sizeof st, 1, out) != 1) {
            return fail("cannot write the output");
        }
    }
    return 0;
}

/* E2E Profile 1 on n frames (the "LRTE2E1" file: after the controller, n records of 20 bytes: the data
 * ID and the epoch (uint16 each), the frame's length (uint8), 1 to start the counter check afresh with
 * the next byte's max_delta (uint8 each), a byte 0, the frame's 8 bytes, the received counter (int32)).
 * Per record out: the frame's Profile 1 CRC from its data ID's and epoch's start (uint8), three bytes
 * 0, the counter check's verdict and its last counter (int32 each), its lost and resync counts
 * (uint32 each). */
static int check_e2e(FILE *in, FILE *out, uint32_t n)
{
    lrt_e2e_counter_check c;
    uint32_t i;
    (void)lrt_e2e_counter_init(&c, 4);
    for (i = 0; i < n; ++i) {
        uint8_t rec[20], head[4] = {0u, 0u, 0u, 0u};
        uint16_t data_id, epoch;
        int32_t counter, words[2];
        uint32_t counts[2];
        if (!read_exact(in, rec, sizeof rec)) return fail("a short input");
        data_id = (uint16_t)(rec[0] | (uint16_t)(rec[1] << 8));
        epoch = (uint16_t)(rec[2] | (uint16_t)(rec[3] << 8));
        (void)memcpy(&counter, &rec[16], sizeof counter);
        if (rec[4] > 8u) return fail("a frame longer than 8 bytes");
        if (rec[5] != 0u && lrt_e2e_counter_init(&c, (int32_t)rec[6]) != 0) return fail("a max_delta outside 1..14");
        head[0] = lrt_e2e_p01_crc(&rec[8], rec[4], lrt_e2e_epoch_start(lrt_e2e_data_id_start(data_id), epoch));
        words[0] = lrt_e2e_counter_accept(&c, counter);
        words[1] = c.last;
        counts[0] = c.lost;
        counts[1] = c.resyncs;
        if (fwrite(head, sizeof head, 1, out) != 1 || fwrite(words, sizeof words, 1, out) != 1
            || fwrite(counts, sizeof counts, 1, out) != 1) {
            return fail("cannot write the output");
        }
    }
    return 0;
}

/* The codec on n records (the "LRTCOD1" file: after the controller, uint32 sizeof(lrt_message), uint32
 * m, m lrt_message as the host's core holds them (the DBC's messages), then n records of 80 bytes:
 * the message's index (uint8), 0 to encode or 1 to decode (uint8), the frame's length (uint8), a byte 0,
 * the alive counter (int32), the CRC's start (uint8), three bytes 0, the frame's 8 bytes (to decode),
 * 8 doubles (the values to encode)). Per record out: the result and the bad signal's index or the
 * counter (int32 each), the frame's 8 bytes (encoded, zero if refused), 8 doubles (decoded, zero
 * beyond those written). */
#define CODEC_MESSAGES 32u

static int check_codec(FILE *in, FILE *out, uint32_t n)
{
    lrt_message table[CODEC_MESSAGES];
    uint32_t size, m, i;
    if (!read_exact(in, &size, sizeof size) || size != (uint32_t)sizeof(lrt_message)) {
        return fail("the message's size differs from the target's lrt_message");
    }
    if (!read_exact(in, &m, sizeof m) || m > CODEC_MESSAGES || !read_exact(in, table, m * sizeof(lrt_message))) {
        return fail("a short input");
    }
    for (i = 0; i < n; ++i) {
        uint8_t head[4], start[4], frame[8], encoded[8];
        int32_t counter, words[2];
        double values[8], decoded[8];
        if (!read_exact(in, head, sizeof head) || !read_exact(in, &counter, sizeof counter)
            || !read_exact(in, start, sizeof start) || !read_exact(in, frame, sizeof frame)
            || !read_exact(in, values, sizeof values)) {
            return fail("a short input");
        }
        if (head[0] >= m) return fail("a message index beyond the table");
        (void)memset(encoded, 0, sizeof encoded);
        (void)memset(decoded, 0, sizeof decoded);
        if (head[1] == 0u) {
            words[0] = lrt_codec_encode(&table[head[0]], values, counter, start[0], encoded, &words[1]);
        } else {
            words[0] = lrt_codec_decode(&table[head[0]], frame, head[2], start[0], decoded, &counter, &words[1]);
            if (words[0] == LRT_CODEC_OK) words[1] = counter;
        }
        if (fwrite(words, sizeof words, 1, out) != 1 || fwrite(encoded, sizeof encoded, 1, out) != 1
            || fwrite(decoded, sizeof decoded, 1, out) != 1) {
            return fail("cannot write the output");
        }
    }
    return 0;
}

/* The flight loop's clock: SysTick's interrupt, once a period (startup.c's vector table). */
void lrt_target_systick(void);
static volatile uint32_t periods_begun;

void lrt_target_systick(void)
{
    ++periods_begun;
}

/* SysTick counts since the loop's clock started (a period's interrupt comes as the counter reaches
 * 0; it reloads on the next count): the periods begun and the counts into the current one, read
 * again if an interrupt came between them, or while the counter is at 0 (its interrupt may not have
 * been taken yet): +-1 count. */
static uint32_t loop_time(uint32_t period, uint32_t *begun)
{
    uint32_t counter;
    do {
        *begun = periods_begun;
        counter = SYST_CVR;
    } while (counter == 0u || *begun != periods_begun);
    return *begun * period + (period - counter);
}

/* Asleep until a period after `begun` has begun. The check and the WFI run with interrupts masked
 * (PRIMASK): an interrupt that comes between them stays pending and wakes the WFI at once, instead
 * of being taken before it and leaving the loop asleep for a whole period. */
static void sleep_until_after(uint32_t begun)
{
    for (;;) {
        __asm volatile("cpsid i" ::: "memory");
        if (periods_begun != begun) {
            __asm volatile("cpsie i" ::: "memory");
            return;
        }
        __asm volatile("wfi");
        __asm volatile("cpsie i" ::: "memory");   /* the pending interrupt is taken here */
    }
}

/* The flight loop (the "LRTLOP1" file: after the controller, the lrt_supervisor_config's bytes, the
 * tick's period in SysTick counts (uint32), then n records of the law's six inputs, as "LRTCHK1"'s,
 * and two uint32: the busy-loop iterations to add to that tick's work (the host's planted overruns)
 * and 0). SysTick interrupts every period; each tick sleeps (WFI) until its period begins, runs the
 * law and the supervisor's step (armed from the first tick, every input fresh, the peer alive), then
 * asks whether the next period began during that work: an overrun, counted and reported, and the
 * next tick then starts at once, late, instead of a period later. The inputs are read and the
 * outputs written in a tick's slack, outside its timed work. Per tick out: tau_out[2] (doubles), the
 * lifecycle (int32), the law's status, the work's SysTick counts (loop_time's, +-1), 1 if it overran (uint32 each);
 * after the ticks: the overruns, the first overrun's tick (n if none) and the most counts a tick's
 * work took (uint32 each). */
static int flight_loop(FILE *in, FILE *out, const lrt_controller *ctl, uint32_t n)
{
    lrt_supervisor_config cfg;
    lrt_supervisor_state st;
    uint32_t period, i, overruns = 0u, first = n, worst = 0u, late = 0u, begun = 0u;
    if (!read_exact(in, &cfg, sizeof cfg) || !read_exact(in, &period, sizeof period)) return fail("a short input");
    if (period < 2u || period > 0x01000000u) return fail("the period is not 2 to 2^24 SysTick counts");
    (void)memset(&st, 0, sizeof st);
    lrt_supervisor_init(&st, 1);
    SYST_CSR = 0u;
    SYST_RVR = period - 1u;
    SYST_CVR = 0u;
    periods_begun = 0u;
    SYST_CSR = 7u;    /* enabled, its interrupt, the processor clock */
    for (i = 0; i < n; ++i) {
        double rec[6], tau_out[2];
        uint32_t stall[2], start, end, work, k, words[4], now;
        lrt_joint_state state;
        lrt_foot_force force;
        lrt_impedance_output result;
        lrt_supervisor_input sin_;
        int32_t lifecycle;
        if (!read_exact(in, rec, sizeof rec) || !read_exact(in, stall, sizeof stall)) return fail("a short input");
        if (late == 0u) {
            sleep_until_after(begun);   /* the slack: asleep until the next period begins */
        }
        start = loop_time(period, &begun);
        law_inputs(rec, &state, &force);
        (void)lrt_impedance_torque(ctl, &state, &force, &result);
        (void)memset(&sin_, 0, sizeof sin_);
        sin_.q[0] = rec[0];
        sin_.q[1] = rec[1];
        sin_.status = result.status;
        sin_.law_evaluated = 1;
        sin_.peer_alive = 1;
        sin_.requests = (i == 0u) ? (uint32_t)LRT_REQUEST_ARM : 0u;
        lifecycle = lrt_supervisor_step(&cfg, ctl, &st, &sin_, result.tau, tau_out);
        for (k = 0u; k < stall[0]; ++k) {
            __asm volatile("nop");
        }
        end = loop_time(period, &now);
        late = (now != begun) ? 1u : 0u;  /* the next period began during the work (counted once, however many) */
        work = end - start;
        if (late != 0u) {
            ++overruns;
            if (first == n) first = i;
            begun = now;                  /* the next tick's period has begun: it starts at once */
        }
        if (work > worst) worst = work;
        words[0] = (uint32_t)lifecycle;
        words[1] = result.status;
        words[2] = work;
        words[3] = late;
        if (fwrite(tau_out, sizeof tau_out, 1, out) != 1 || fwrite(words, sizeof words, 1, out) != 1) {
            return fail("cannot write the output");
        }
    }
    SYST_CSR = 0u;
    {
        const uint32_t summary[3] = {overruns, first, worst};
        if (fwrite(summary, sizeof summary, 1, out) != 1) return fail("cannot write the output");
    }
    return 0;
}

int main(int argc, char **argv)
{
    static const char magic_law[8] = {'L', 'R', 'T', 'C', 'H', 'K', '1', '\n'};
    static const char magic_supervisor[8] = {'L', 'R', 'T', 'S', 'U', 'P', '1', '\n'};
    static const char magic_schedule[8] = {'L', 'R', 'T', 'S', 'C', 'H', '1', '\n'};
    static const char magic_tripod[8] = {'L', 'R', 'T', 'T', 'R', 'I', '1', '\n'};
    static const char magic_loop[8] = {'L', 'R', 'T', 'L', 'O', 'P', '1', '\n'};
    static const char magic_e2e[8] = {'L', 'R', 'T', 'E', '2', 'E', '1', '\n'};
    static const char magic_codec[8] = {'L', 'R', 'T', 'C', 'O', 'D', '1', '\n'};
    static const char magic_out[8] = {'L', 'R', 'T', 'O', 'U', 'T', '1', '\n'};
    char magic[8];
    uint32_t size, n;
    lrt_controller ctl;
    FILE *in, *out;
    int law, schedule, tripod, loop, e2e, codec, code;
    if (argc < 3) return fail("usage: core_check INPUT OUTPUT");
    in = fopen(argv[1], "rb");
    if (in == NULL) return fail("cannot open the input");
    out = fopen(argv[2], "wb");
    if (out == NULL) return fail("cannot open the output");
    if (!read_exact(in, magic, sizeof magic)) return fail("a short input");
    law = memcmp(magic, magic_law, sizeof magic) == 0;
    schedule = memcmp(magic, magic_schedule, sizeof magic) == 0;
    tripod = memcmp(magic, magic_tripod, sizeof magic) == 0;
    loop = memcmp(magic, magic_loop, sizeof magic) == 0;
    e2e = memcmp(magic, magic_e2e, sizeof magic) == 0;
    codec = memcmp(magic, magic_codec, sizeof magic) == 0;
    if (!law && !schedule && !tripod && !loop && !e2e && !codec && memcmp(magic, magic_supervisor, sizeof magic) != 0) {
        return fail("not a core_check input");
    }
    if (!read_exact(in, &size, sizeof size) || size != (uint32_t)sizeof ctl) {
        return fail("the controller's size differs from the target's lrt_controller");
    }
    if (!read_exact(in, &ctl, sizeof ctl) || !read_exact(in, &n, sizeof n)) return fail("a short input");
    if (fwrite(magic_out, 1, sizeof magic_out, out) != sizeof magic_out || fwrite(&n, sizeof n, 1, out) != 1) {
        return fail("cannot write the output");
    }
    systick_start();
    if (law) {
        code = check_law(in, out, &ctl, n);
    } else if (schedule) {
        code = check_schedule(in, out, &ctl, n);
    } else if (tripod) {
        code = check_tripod_lifecycle(in, out, &ctl, n);
    } else if (loop) {
        code = flight_loop(in, out, &ctl, n);
    } else if (e2e) {
        code = check_e2e(in, out, n);
    } else if (codec) {
        code = check_codec(in, out, n);
    } else {
        code = check_supervisor(in, out, &ctl, n);
    }
    if (code != 0) return code;
    if (fclose(out) != 0) return fail("cannot close the output");
    (void)fclose(in);
    return 0;
}
