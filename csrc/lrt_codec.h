/*
 * lrt_codec.h -- the node's frames <-> physical values, by the DBC's signal layout (lander.dbc),
 * with the E2E Profile 1 header (lrt_e2e.h) in bytes 0 and 1 (docs/can.md).
 *
 * A message is described by an lrt_message (its ID, length and signals after the E2E header's Crc
 * and Counter: Intel byte order, start bit, length, sign, scale, offset, range), which the caller
 * owns: the host's node fills it from the DBC (lander_rt.protocol.codec, through lander_rt.core),
 * a flight build from the initializer `lrt_dbc.h` holds. Encoding rounds half to even (rint in the
 * default rounding mode, as the host's Python round) and refuses a value outside its range;
 * decoding rejects a wrong length, a wrong CRC and an out-of-range value.
 *
 * Pure functions of caller-owned structs: no globals, no allocation, no I/O.
 */
#ifndef LRT_CODEC_H
#define LRT_CODEC_H

#include <stddef.h>
#include <stdint.h>

enum { LRT_CODEC_MAX_SIGNALS = 8 };

/* lrt_codec_encode's and lrt_codec_decode's results (lander_rt.protocol.rejection.Rejection's values). */
enum {
    LRT_CODEC_OK = 0,
    LRT_CODEC_LENGTH = 1,            /* not the message's length */
    LRT_CODEC_CRC = 2,               /* the E2E CRC does not match */
    LRT_CODEC_RANGE = 3              /* a value outside its signal's range */
};

typedef struct {
    int32_t start;                   /* bit, Intel numbering (bit 0 the LSB of byte 0) */
    int32_t length;                  /* bits, 1..32 */
    int32_t is_signed;               /* 1: two's complement */
    double scale;                    /* physical = raw * scale + offset */
    double offset;
    double minimum;                  /* the physical range, both ends in it */
    double maximum;
} lrt_signal;

typedef struct {
    uint32_t frame_id;               /* the CAN ID, the E2E data ID */
    int32_t length;                  /* bytes, 2..8 */
    int32_t n_signals;               /* 0..LRT_CODEC_MAX_SIGNALS */
    lrt_signal signal[LRT_CODEC_MAX_SIGNALS];
} lrt_message;

/* The frame (m->length bytes into frame) for n_signals physical values and an alive counter (taken
 * modulo 15), its CRC from crc_start (lrt_e2e_data_id_start, or lrt_e2e_epoch_start in lockstep).
 * LRT_CODEC_OK, or LRT_CODEC_RANGE with *bad the first value outside its range (frame untouched). */
int32_t lrt_codec_encode(const lrt_message *m, const double *values, int32_t counter, uint8_t crc_start,
                         uint8_t *frame, int32_t *bad);

/* The physical values (n_signals into values) and the alive counter of a received frame of len bytes.
 * LRT_CODEC_OK; LRT_CODEC_LENGTH, LRT_CODEC_CRC, or LRT_CODEC_RANGE with *bad the first signal outside
 * its range (values before it written). */
int32_t lrt_codec_decode(const lrt_message *m, const uint8_t *frame, size_t len, uint8_t crc_start, double *values,
                         int32_t *counter, int32_t *bad);

#endif /* LRT_CODEC_H */
