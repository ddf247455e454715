/*
 * lrt_codec.c -- frames <-> physical values by the DBC's layout, with E2E Profile 1 (lrt_codec.h).
 */
#include "lrt_codec.h"

#include <math.h>

#include "lrt_e2e.h"

static uint64_t mask_of(int32_t length)
{
    return (length >= 64) ? ~(uint64_t)0u : (((uint64_t)1u << (uint32_t)length) - 1u);
}

static int within(const lrt_signal *s, double v)
{
    return ((v >= s->minimum) && (v <= s->maximum)) ? 1 : 0;
}

int32_t lrt_codec_encode(const lrt_message *m, const double *values, int32_t counter, uint8_t crc_start,
                         uint8_t *frame, int32_t *bad)
{
    const int32_t modulo = LRT_E2E_COUNTER_MODULO;
    const int32_t alive = ((counter % modulo) + modulo) % modulo;
    uint64_t raw = (uint64_t)(uint32_t)alive << 8;
    int32_t result = LRT_CODEC_OK;
    int32_t i;
    *bad = -1;
    for (i = 0; (i < m->n_signals) && (result == LRT_CODEC_OK); ++i) {
        const lrt_signal *s = &m->signal[i];
        if (within(s, values[i]) == 0) {
            *bad = i;
            result = LRT_CODEC_RANGE;
        } else {
            const int64_t q = (int64_t)rint((values[i] - s->offset) / s->scale);
            raw |= ((uint64_t)q & mask_of(s->length)) << (uint32_t)s->start;
        }
    }
    if (result == LRT_CODEC_OK) {
        int32_t b;
        for (b = 0; b < m->length; ++b) {
            const uint32_t shift = 8u * (uint32_t)b;
            frame[b] = (uint8_t)((raw >> shift) & 0xFFu);
        }
        frame[0] = lrt_e2e_p01_crc(frame, (size_t)m->length, crc_start);
    }
    return result;
}

int32_t lrt_codec_decode(const lrt_message *m, const uint8_t *frame, size_t len, uint8_t crc_start, double *values,
                         int32_t *counter, int32_t *bad)
{
    int32_t result = LRT_CODEC_OK;
    *bad = -1;
    if (len != (size_t)m->length) {
        result = LRT_CODEC_LENGTH;
    } else if (lrt_e2e_p01_crc(frame, len, crc_start) != frame[0]) {
        result = LRT_CODEC_CRC;
    } else {
        uint64_t raw = 0u;
        size_t b;
        int32_t i;
        for (b = 0u; b < len; ++b) {
            const uint32_t shift = 8u * (uint32_t)b;
            raw |= (uint64_t)frame[b] << shift;
        }
        for (i = 0; (i < m->n_signals) && (result == LRT_CODEC_OK); ++i) {
            const lrt_signal *s = &m->signal[i];
            const uint64_t u = (raw >> (uint32_t)s->start) & mask_of(s->length);
            const uint32_t top = (uint32_t)s->length - 1u;
            const uint64_t span = (uint64_t)1u << (uint32_t)s->length;
            const int64_t sign = ((s->is_signed != 0) && (((u >> top) & 1u) != 0u)) ? (int64_t)span : 0;
            const int64_t whole = (int64_t)u - sign;
            const double phys = (double)whole * s->scale + s->offset;
            values[i] = phys;
            if (within(s, phys) == 0) {
                *bad = i;
                result = LRT_CODEC_RANGE;
            }
        }
        const uint32_t nibble = (uint32_t)frame[1] & 0x0Fu;
        *counter = (int32_t)nibble;
    }
    return result;
}
