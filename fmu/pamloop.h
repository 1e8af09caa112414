/*
 * pamloop: the native closed loop, one call per run. The C control-law core
 * (pamctl_step, its public API only) and the C rig (pamrig_step around mj_step) in the
 * order of pamsim.loop.run_loop: at period k read y_k, u_k = law(y_k, r_(k+preview)),
 * eq. 3, record row k (with the plant's state before the step), step the plant to k+1;
 * and the rig open loop on a given input sequence (pamloop_open).
 * No Python per control period; pamsim.fmi.native builds it into a cache folder and
 * calls it through ctypes on the Python plant's own mjModel and mjData.
 */
#ifndef PAMLOOP_H
#define PAMLOOP_H

#include <stddef.h>

#include "pamctl.h"
#include "pamrig.h"

#if defined(__GNUC__)
#define PAMLOOP_API __attribute__((visibility("default")))
#else
#define PAMLOOP_API
#endif

/* Return codes: PAMRIG_* of the rig, and these for the controller. */
enum { PAMLOOP_ECONTROL = 10 };

/* The record, n_steps rows; any column may be NULL. */
typedef struct {
    double *y;       /* measured angle y_k [deg] */
    double *u;       /* differential pressure u_k [MPa] */
    double *p_a;     /* eq. 3 of u_k [MPa] */
    double *p_p;
    double *e;       /* the law's error, surface and disturbance estimate [deg] */
    double *s;
    double *p_hat;
    double *state;   /* n_steps x PAMRIG_N_STATE: the plant's state at k, before its step */
} pamloop_record;

/* Run n_steps periods from rest at theta0 [deg].
 *   ctl_real, ctl_ints: the controller's variables by value reference, as a controller
 *     FMU holds them (fmu/variables.py); law: its name there ("dfismc", "dsmc", or
 *     "pi-smith", the baseline of pismith.h with the loop's own variables);
 *   ref: the reference at k = 0 .. n_steps + preview - 1 [deg], preview = the law's;
 *   p0_mpa, p_max_mpa: eq. 3 of the loop (run_loop's: the actuator's P0, the valves'
 *     range of pamsim.pressure);
 *   y0: the measurement at the start (the Python plant's reset draws its noise);
 *   noise: n_noise potentiometer noise samples [V] for the following measurements, or
 *     NULL to use the rig's own generator.
 * *done receives the periods completed; on an error msg says why. */
PAMLOOP_API int pamloop_run(mjModel *m, mjData *d, const pamrig_config *rig,
                            const double *ctl_real, const long long *ctl_ints,
                            const char *law,
                            const double *ref, long n_steps, long preview, double p0_mpa,
                            double p_max_mpa, double theta0_deg,
                            double y0, const double *noise, long n_noise, pamloop_record *rec,
                            long *done, char *msg, size_t msg_len);

/* The rig open loop (identification, authority): from rest at theta0 [deg], n_steps
 * periods of Plant.step(du[k]) (dP [MPa] split by eq. 3 with the rig's P0 and range);
 * y[k] receives the measured angle after step k [deg]. noise: n_noise potentiometer
 * noise samples [V] for those measurements, or NULL for the rig's own generator.
 * *done receives the periods completed; on an error msg says why. */
PAMLOOP_API int pamloop_open(mjModel *m, mjData *d, const pamrig_config *rig,
                             const double *du, long n_steps, double theta0_deg,
                             const double *noise, long n_noise, double *y, long *done,
                             char *msg, size_t msg_len);

/* sizeof(pamrig_config) and PAMRIG_N_STATE, for the caller's layout check. */
PAMLOOP_API size_t pamloop_sizeof_config(void);
PAMLOOP_API int pamloop_n_state(void);
/* The number of value references the controller arrays must hold. */
PAMLOOP_API int pamloop_n_vr(void);

#endif /* PAMLOOP_H */
