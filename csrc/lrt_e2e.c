/*
 * lrt_e2e.c -- AUTOSAR E2E Profile 1: the CRC-8 and the alive counter's check (lrt_e2e.h).
 */
#include "lrt_e2e.h"

/* One byte into the SAE J1850 register (polynomial 0x1D, MSB first), bit by bit. */
static uint8_t crc8_byte(uint8_t crc, uint8_t byte)
{
    uint32_t c = (uint32_t)crc ^ (uint32_t)byte;
    int bit;
    for (bit = 0; bit < 8; ++bit) {
        c = ((c & 0x80u) != 0u) ? (((c << 1) ^ 0x1Du) & 0xFFu) : ((c << 1) & 0xFFu);
    }
    return (uint8_t)c;
}

uint8_t lrt_e2e_crc8(const uint8_t *data, size_t len, uint8_t start, int32_t first_call)
{
    uint8_t crc = (first_call != 0) ? 0xFFu : (uint8_t)(start ^ 0xFFu);
    size_t i;
    for (i = 0; i < len; ++i) {
        crc = crc8_byte(crc, data[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

uint8_t lrt_e2e_data_id_start(uint16_t data_id)
{
    const uint8_t low = (uint8_t)(data_id & 0xFFu);
    const uint8_t high = (uint8_t)((uint32_t)data_id >> 8);
    return lrt_e2e_crc8(&high, 1u, lrt_e2e_crc8(&low, 1u, 0xFFu, 0), 0);
}

uint8_t lrt_e2e_epoch_start(uint8_t start, uint16_t epoch)
{
    const uint8_t bytes[2] = {(uint8_t)(epoch & 0xFFu), (uint8_t)((uint32_t)epoch >> 8)};
    return lrt_e2e_crc8(bytes, 2u, start, 0);
}

uint8_t lrt_e2e_p01_crc(const uint8_t *frame, size_t len, uint8_t start)
{
    uint8_t crc = (uint8_t)(start ^ 0xFFu);
    size_t i;
    for (i = 1u; i < len; ++i) {
        crc = crc8_byte(crc, frame[i]);
    }
    return crc;
}

int32_t lrt_e2e_counter_init(lrt_e2e_counter_check *c, int32_t max_delta)
{
    int32_t result = -1;
    if ((max_delta >= 1) && (max_delta < LRT_E2E_COUNTER_MODULO)) {
        c->max_delta = max_delta;
        c->last = -1;
        c->candidate = -1;
        c->lost = 0u;
        c->resyncs = 0u;
        result = 0;
    }
    return result;
}

int32_t lrt_e2e_counter_accept(lrt_e2e_counter_check *c, int32_t counter)
{
    int32_t verdict;
    if ((counter < 0) || (counter >= LRT_E2E_COUNTER_MODULO)) {
        verdict = LRT_E2E_COUNTER;
    } else if (c->last < 0) {
        c->last = counter;
        verdict = LRT_E2E_ACCEPTED;
    } else {
        const int32_t delta = (counter - c->last + LRT_E2E_COUNTER_MODULO) % LRT_E2E_COUNTER_MODULO;
        if (delta == 0) {
            verdict = LRT_E2E_REPEATED;
        } else if (delta <= c->max_delta) {
            c->lost += (uint32_t)delta - 1u;
            c->last = counter;
            c->candidate = -1;
            verdict = LRT_E2E_ACCEPTED;
        } else if ((c->candidate >= 0)
                   && (((counter - c->candidate + LRT_E2E_COUNTER_MODULO) % LRT_E2E_COUNTER_MODULO) == 1)) {
            c->last = counter;
            c->candidate = -1;
            ++c->resyncs;
            verdict = LRT_E2E_ACCEPTED;
        } else {
            c->candidate = counter;
            verdict = LRT_E2E_SEQUENCE;
        }
    }
    return verdict;
}

void lrt_e2e_counter_reset(lrt_e2e_counter_check *c)
{
    c->last = -1;
    c->candidate = -1;
}
