/*
 * pismith: the PI-Smith baseline of pamsim in portable C99 (controllers/smith.py), step
 * for step, for the native closed loop (fmu/pamloop.c). It is not one of the paper's
 * laws and has no FMU of its own.
 *
 * A PI on a Smith predictor of the SOPDT model (eq. 4), with feedforward from the
 * previewed reference and back-calculation anti-windup. The gains arrive resolved
 * (controllers.PISmith applies the SIMC rule); every expression keeps the operand
 * order of the Python reference, so the two agree to rounding.
 *
 * Units as in the Python API: angles [deg], pressures [MPa], time [s].
 */
#ifndef PISMITH_H
#define PISMITH_H

#include <stddef.h>

#include "pamctl.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double a1, a2, b1, b2;  /* design model, eq. 4 */
    long d;                 /* its dead time [samples] */
    double ts;              /* sample time [s] */
    double u_min, u_max;    /* differential pressure limits [MPa] */
    double p0_mpa, p_max_mpa;  /* eq. 3 of the outputs P_A, P_P [MPa] */
    double kp;              /* proportional gain [MPa/deg], >= 0 */
    double ti_s;            /* integral time [s], > 0 */
    double tt_s;            /* tracking time of the anti-windup [s], > 0 */
    double feedforward;     /* weight of the feedforward, [0, 1] */
} pismith_params;

typedef struct {
    pismith_params p;
    pamctl_calloc_fn alloc;
    pamctl_free_fn release;
    /* controllers.model.DelayFreeCopy */
    double *ring;           /* ym_{k-d} .. ym_k, d + 1 of them */
    long pos;               /* index of ym_{k-d} */
    double now, before, u1;
    /* PISmith */
    int has_r;
    double r_before, r_now; /* r_(k+d-1), r_(k+d): the previewed history */
    double i;               /* integral term [MPa] */
} pismith;

/* Check the parameters, allocate the model's history with alloc and reset. On failure
 * a message naming the value goes to msg and nothing stays allocated (PAMCTL_* codes). */
int pismith_init(pismith *c, const pismith_params *p, pamctl_calloc_fn alloc,
                 pamctl_free_fn release, char *msg, size_t msg_len);

/* Back to the state before the first step. */
void pismith_reset(pismith *c);

/* One control period (PISmith.step): measured angle y_k [deg] and the reference d + 1
 * samples ahead [deg]; out->s is NaN (no surface), out->p_hat the predictor's mismatch.
 * On PAMCTL_EINPUT / PAMCTL_ENUM the state and *out are unchanged. */
int pismith_step(pismith *c, double y_deg, double ref_ahead_deg, pamctl_out *out);

/* Release the history (safe on a zeroed or already freed controller). */
void pismith_free(pismith *c);

#ifdef __cplusplus
}
#endif

#endif /* PISMITH_H */
