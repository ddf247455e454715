/*
 * lrt_e2e.h -- AUTOSAR E2E Profile 1 on the node's frames: the CRC-8 (SAE J1850, polynomial 0x1D)
 * and the receiver's check of the 4-bit alive counter (docs/can.md, "E2E").
 *
 * Every control frame: byte 0 the CRC, the low nibble of byte 1 the counter (0..14), data ID = the
 * frame's CAN ID, both of its bytes in the CRC (E2E_P01_DATAID_BOTH), and in lockstep the tick's
 * epoch (two bytes the counter does not carry) after them. The host's node (lander_rt.protocol.e2e,
 * through lander_rt.core) and a flight computer run this one implementation.
 *
 * Pure functions of caller-owned structs: no globals, no allocation, no I/O.
 */
#ifndef LRT_E2E_H
#define LRT_E2E_H

#include <stddef.h>
#include <stdint.h>

/* Profile 1 counters run 0..14; 15 is invalid. */
enum { LRT_E2E_COUNTER_MODULO = 15 };

/* lrt_e2e_counter_accept's verdicts (lander_rt.protocol.rejection.Rejection's values). */
enum {
    LRT_E2E_ACCEPTED = 0,
    LRT_E2E_REPEATED = 4,            /* the last accepted counter again: a replay or a duplicate */
    LRT_E2E_SEQUENCE = 5,            /* a jump beyond max_delta: old or reordered frames, or a lost sequence */
    LRT_E2E_COUNTER = 8              /* not a Profile 1 counter (15, or outside 0..15) */
};

/* AUTOSAR's Crc_CalculateCRC8 (SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF) of
 * len bytes, chained: first_call != 0 starts afresh, else it continues from start (a previous
 * call's result). */
uint8_t lrt_e2e_crc8(const uint8_t *data, size_t len, uint8_t start, int32_t first_call);

/* The CRC register after a data ID's two bytes, low byte first (constant per frame kind). */
uint8_t lrt_e2e_data_id_start(uint16_t data_id);

/* The register after a data ID's start and a lockstep tick's epoch (two bytes, low first). */
uint8_t lrt_e2e_epoch_start(uint8_t start, uint16_t epoch);

/* The Profile 1 CRC of a frame of len bytes (byte 0, the CRC's own, excluded) from a start. */
uint8_t lrt_e2e_p01_crc(const uint8_t *frame, size_t len, uint8_t start);

/* The receiving side of one frame kind's alive counter. Every counter is compared with the last
 * accepted one: a rejected frame never becomes the reference. A frame beyond the window is kept as
 * a candidate; the next frame whose counter follows the candidate by one is accepted and becomes the
 * reference (a resynchronisation, as AUTOSAR's SyncCounter), so a lone frame beyond the window costs
 * nothing. */
typedef struct {
    int32_t max_delta;               /* 1..14: the largest accepted jump */
    int32_t last;                    /* the last accepted counter; -1: none yet */
    int32_t candidate;               /* a counter beyond the window, for resynchronisation; -1: none */
    uint32_t lost;                   /* frames skipped by accepted jumps (lost in sequence) */
    uint32_t resyncs;                /* resynchronisations */
} lrt_e2e_counter_check;

/* Start a check: 0, or -1 with the check left untouched if max_delta is outside 1..14. */
int32_t lrt_e2e_counter_init(lrt_e2e_counter_check *c, int32_t max_delta);

/* One received counter: LRT_E2E_ACCEPTED, _COUNTER, _REPEATED or _SEQUENCE. */
int32_t lrt_e2e_counter_accept(lrt_e2e_counter_check *c, int32_t counter);

/* Forget the last accepted counter and the candidate (after a reset: the next frame is the reference). */
void lrt_e2e_counter_reset(lrt_e2e_counter_check *c);

#endif /* LRT_E2E_H */
