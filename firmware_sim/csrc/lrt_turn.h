/*
 * lrt_turn.h -- the fast engines' sines and cosines, turned from a step's start by an increment
 * (ground side: lrt_plant.c's single leg, lrt_tripod.c's tripod).
 *
 * sin(a + d) = sin a cos d + cos a sin d: the start's sin a, cos a (libm's, or carried) and sin d,
 * cos d of the increment d from their Taylor series below LRT_SMALL_ANGLE_RAD (to d^9 and d^10:
 * the first term left out is below 1e-18 of d there, under an ulp), libm's above.
 */
#ifndef LRT_TURN_H
#define LRT_TURN_H

#include <math.h>

#define LRT_SMALL_ANGLE_RAD 0.05

/* sin and cos of an increment d (rad). */
static inline void lrt_small_sincos(double d, double *s, double *c)
{
    if (fabs(d) <= LRT_SMALL_ANGLE_RAD) {
        const double d2 = d * d;
        *s = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0)
                                                                              * (1.0 - d2 * (1.0 / 72.0)))));
        *c = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)
                                                              * (1.0 - d2 * (1.0 / 56.0) * (1.0 - d2 * (1.0 / 90.0)))));
    } else {
        *s = sin(d);
        *c = cos(d);
    }
}

/* An angle's sine s0 and cosine c0 turned by d (rad): the angle + d's, into *s, *c. */
static inline void lrt_turn_angle(double s0, double c0, double d, double *s, double *c)
{
    double sd, cd;
    lrt_small_sincos(d, &sd, &cd);
    *s = s0 * cd + c0 * sd;
    *c = c0 * cd - s0 * sd;
}

#endif /* LRT_TURN_H */
