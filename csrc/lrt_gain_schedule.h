/*
 * lrt_gain_schedule.h -- gains chosen on board from the navigation estimate of
 * the descent velocity, latched at touchdown (docs/schedule.md).
 *
 * A schedule is a table of descent-velocity bands, each with its impedance
 * gains. Each control tick, before the law, lrt_schedule_step() takes the sensed
 * normal force and the navigation estimate and returns the band whose gains the
 * law uses this tick:
 *
 *   - airborne and not latched, a valid estimate selects its band (an estimate
 *     outside the table takes the nearest band and raises OUT_OF_TABLE); with no
 *     valid estimate, the default band;
 *   - from the first tick the normal force exceeds touchdown_force the gains are
 *     frozen (no change during the touchdown debounce); above it for
 *     touchdown_ticks consecutive ticks, the band is latched;
 *   - a request (a fresh valid estimate that maps to another band) while frozen
 *     or latched is refused and counted: switching stiffness with the foot in
 *     contact can inject energy (the spring's stored energy jumps with k);
 *   - after a liftoff, the latch opens only once the force has stayed at or below
 *     the threshold for reselect_airborne_ticks and a fresh, valid estimate inside
 *     the table has arrived during that flight (a lander at rest reads its small
 *     weight as airborne, but estimates a velocity near zero: outside the table).
 *
 * Freestanding C99: no allocation, no globals.
 */
#ifndef LRT_GAIN_SCHEDULE_H
#define LRT_GAIN_SCHEDULE_H

#include <stdint.h>

#include "lrt_impedance.h"

enum { LRT_SCHEDULE_MAX_BANDS = 8 };

/* Band i covers descent velocities edge[i] <= v < edge[i + 1] (m/s, negative
 * down, edges increasing: band 0 is the fastest descent). */
typedef struct {
    int32_t n_bands;                                   /* 1 .. LRT_SCHEDULE_MAX_BANDS */
    double edge[LRT_SCHEDULE_MAX_BANDS + 1];           /* m/s, strictly increasing, n_bands + 1 used */
    lrt_impedance_gains gains[LRT_SCHEDULE_MAX_BANDS]; /* each band's gains */
    int32_t default_band;                              /* with no valid estimate */
    double touchdown_force;                            /* N: sensed normal force above this is contact */
    int32_t touchdown_ticks;                           /* contact this many consecutive ticks latches */
    int32_t reselect_airborne_ticks;                   /* after a latch: airborne this long before re-selecting */
} lrt_gain_schedule;

/* The navigation estimate as the controller holds it this tick. */
typedef struct {
    int32_t valid;                 /* accepted (E2E), its validity flag set, not stale */
    int32_t fresh;                 /* a new estimate was accepted this tick */
    double descent_velocity;       /* m/s, negative down */
} lrt_nav_estimate;

/* Flags of the last step (OR-ed). */
enum {
    LRT_SCHEDULE_OUT_OF_TABLE = 1,  /* the estimate lies outside the table: the nearest band */
    LRT_SCHEDULE_FROZEN = 2,        /* the normal force is above the threshold: no change */
    LRT_SCHEDULE_LATCHED = 4,       /* latched at touchdown */
    LRT_SCHEDULE_REFUSED = 8,       /* a request was refused this tick */
    LRT_SCHEDULE_NO_ESTIMATE = 16   /* no valid estimate: the default band while selecting */
};

typedef struct {
    int32_t band;                  /* the band in use */
    int32_t latched;
    int32_t contact_ticks;         /* consecutive ticks above the threshold */
    int32_t airborne_ticks;        /* consecutive ticks at or below it */
    int32_t fresh_in_flight;       /* a fresh valid in-table estimate arrived in this flight */
    uint32_t flags;                /* LRT_SCHEDULE_* of the last step */
    uint32_t refused;              /* requests refused, in all */
    uint32_t switches;             /* band changes, in all */
    uint32_t out_of_table;         /* fresh estimates outside the table, in all */
} lrt_schedule_state;

/* Result of lrt_schedule_check(). */
enum {
    LRT_SCHEDULE_OK = 0,
    LRT_SCHEDULE_BAD_BANDS = 1,     /* n_bands outside 1 .. LRT_SCHEDULE_MAX_BANDS */
    LRT_SCHEDULE_BAD_EDGES = 2,     /* an edge non-finite or not strictly increasing */
    LRT_SCHEDULE_BAD_GAINS = 3,     /* a band's gains fail lrt_controller_check */
    LRT_SCHEDULE_BAD_DEFAULT = 4,   /* default_band outside the table */
    LRT_SCHEDULE_BAD_LATCH = 5      /* touchdown_force not finite and > 0, or a tick count < 1 */
};

/* LRT_SCHEDULE_OK, or the first problem; ctl gives the bounds of each band's gains
 * (its own gains replaced by the band's). */
int32_t lrt_schedule_check(const lrt_gain_schedule *s, const lrt_controller *ctl);

/* The band of a descent velocity; *outside (if not NULL) is 1 where v lies outside
 * the table (NaN included: the default band) and the nearest band is returned. */
int32_t lrt_schedule_band(const lrt_gain_schedule *s, double v, int32_t *outside);

/* The state before the first tick: the default band, not latched. */
void lrt_schedule_init(const lrt_gain_schedule *s, lrt_schedule_state *st);

/* One tick: the band whose gains the law uses now (st->band). f_normal (N) is the
 * sensed normal force; NaN or +infinity counts as contact (the gains stay), -infinity as none. */
int32_t lrt_schedule_step(const lrt_gain_schedule *s, lrt_schedule_state *st, double f_normal,
                          const lrt_nav_estimate *nav);

/* CRC-32 (IEEE, as lrt_gains_crc32) of the schedule's used fields as little-endian
 * binary64, in this order: n_bands, edge[0 .. n_bands], each band's gains in struct
 * order, default_band, touchdown_force, touchdown_ticks, reselect_airborne_ticks
 * (integers as doubles). */
uint32_t lrt_schedule_crc32(const lrt_gain_schedule *s);

#endif /* LRT_GAIN_SCHEDULE_H */
