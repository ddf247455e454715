/*
 * lrt_gain_schedule.c -- the band selector and its touchdown latch (lrt_gain_schedule.h).
 */
#include "lrt_gain_schedule.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

int32_t lrt_schedule_check(const lrt_gain_schedule *s, const lrt_controller *ctl)
{
    int32_t i;
    if (s->n_bands < 1 || s->n_bands > LRT_SCHEDULE_MAX_BANDS) return LRT_SCHEDULE_BAD_BANDS;
    for (i = 0; i <= s->n_bands; ++i) {
        if (!isfinite(s->edge[i])) return LRT_SCHEDULE_BAD_EDGES;
        if (i > 0 && !(s->edge[i] > s->edge[i - 1])) return LRT_SCHEDULE_BAD_EDGES;
    }
    for (i = 0; i < s->n_bands; ++i) {
        lrt_controller band = *ctl;
        band.gains = s->gains[i];
        if (lrt_controller_check(&band) != LRT_CONFIG_OK) return LRT_SCHEDULE_BAD_GAINS;
    }
    if (s->default_band < 0 || s->default_band >= s->n_bands) return LRT_SCHEDULE_BAD_DEFAULT;
    if (!(isfinite(s->touchdown_force) && s->touchdown_force > 0.0) || s->touchdown_ticks < 1
        || s->reselect_airborne_ticks < 1) {
        return LRT_SCHEDULE_BAD_LATCH;
    }
    return LRT_SCHEDULE_OK;
}

int32_t lrt_schedule_band(const lrt_gain_schedule *s, double v, int32_t *outside)
{
    int32_t i;
    int32_t out = 0;
    int32_t band;
    if (!isfinite(v)) {
        out = 1;
        band = s->default_band;
    } else if (v < s->edge[0]) {
        out = 1;
        band = 0;
    } else if (v >= s->edge[s->n_bands]) {
        out = 1;
        band = s->n_bands - 1;
    } else {
        band = 0;
        for (i = 1; i < s->n_bands; ++i) {
            if (v >= s->edge[i]) {
                band = i;
            }
        }
    }
    if (outside != NULL) {
        *outside = out;
    }
    return band;
}

void lrt_schedule_init(const lrt_gain_schedule *s, lrt_schedule_state *st)
{
    st->band = s->default_band;
    st->latched = 0;
    st->contact_ticks = 0;
    st->airborne_ticks = 0;
    st->fresh_in_flight = 0;
    st->flags = 0u;
    st->refused = 0u;
    st->switches = 0u;
    st->out_of_table = 0u;
}

int32_t lrt_schedule_step(const lrt_gain_schedule *s, lrt_schedule_state *st, double f_normal,
                          const lrt_nav_estimate *nav)
{
    const bool contact = !(f_normal <= s->touchdown_force); /* NaN: contact */
    int32_t outside = 0;
    int32_t want;
    bool frozen;
    const bool valid = nav->valid != 0;
    const bool request = valid && (nav->fresh != 0);   /* a new estimate: a request if it maps elsewhere */
    uint32_t flags = 0u;

    if (contact) {
        if (st->contact_ticks < INT32_MAX) {
            ++st->contact_ticks;
        }
        st->airborne_ticks = 0;
        st->fresh_in_flight = 0;
    } else {
        st->contact_ticks = 0;
        if (st->airborne_ticks < INT32_MAX) {
            ++st->airborne_ticks;
        }
    }
    want = valid ? lrt_schedule_band(s, nav->descent_velocity, &outside) : s->default_band;
    if (request && (outside != 0)) {
        ++st->out_of_table;
    }
    if (!contact && request && (outside == 0)) {
        st->fresh_in_flight = 1;
    }

    if ((st->latched == 0) && (st->contact_ticks >= s->touchdown_ticks)) {
        st->latched = 1;
    }
    if ((st->latched != 0) && !contact && (st->airborne_ticks >= s->reselect_airborne_ticks)
        && (st->fresh_in_flight != 0)) {
        st->latched = 0;  /* a flight long enough, with a fresh estimate inside the table */
    }
    frozen = contact || (st->latched != 0);

    if (want != st->band) {
        if (frozen) {
            if (request) {
                ++st->refused;
                flags |= LRT_SCHEDULE_REFUSED;
            }
        } else {
            st->band = want;
            ++st->switches;
        }
    }
    if (outside != 0) {
        flags |= LRT_SCHEDULE_OUT_OF_TABLE;
    }
    if (contact) {
        flags |= LRT_SCHEDULE_FROZEN;
    }
    if (st->latched != 0) {
        flags |= LRT_SCHEDULE_LATCHED;
    }
    if (!valid && !frozen) {
        flags |= LRT_SCHEDULE_NO_ESTIMATE;
    }
    st->flags = flags;
    return st->band;
}

uint32_t lrt_schedule_crc32(const lrt_gain_schedule *s)
{
    uint32_t crc = 0u;
    int32_t i;
    const int32_t n = (s->n_bands < 0) ? 0 : ((s->n_bands > LRT_SCHEDULE_MAX_BANDS) ? LRT_SCHEDULE_MAX_BANDS : s->n_bands);
    crc = lrt_crc32_double(crc, (double)s->n_bands);
    for (i = 0; i <= n; ++i) {
        crc = lrt_crc32_double(crc, s->edge[i]);
    }
    for (i = 0; i < n; ++i) {
        crc = lrt_crc32_gains(crc, &s->gains[i]);  /* as lrt_gains_crc32 reads them */
    }
    crc = lrt_crc32_double(crc, (double)s->default_band);
    crc = lrt_crc32_double(crc, s->touchdown_force);
    crc = lrt_crc32_double(crc, (double)s->touchdown_ticks);
    crc = lrt_crc32_double(crc, (double)s->reselect_airborne_ticks);
    return crc;
}
