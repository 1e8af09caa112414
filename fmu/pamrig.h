/*
 * pamrig: the host side of the rig, in C99: what the Python plant, pamsim.plant.Plant,
 * does around mj_step, for PAMRig.fmu (model_rig.c) and the native loop (pamloop.c).
 *
 * The rig's physics is not here: the muscles' valves, force law, braid friction and
 * damping, the return spring and the regularised friction are MuJoCo engine plugins
 * (mjcf/plugin/pam.c) that the model names, and MuJoCo evaluates them at every physics
 * step. pamrig puts the run at rest (mj_resetData, both muscles and their command
 * history at P0), writes the commanded pressures into ctrl and an external torque into
 * qfrc_applied, calls mj_step for one control period, checks MuJoCo's warnings, reads
 * the state and samples the potentiometer through the ADC (the DAQ, which is not part
 * of the MuJoCo model).
 *
 * pamrig_params.h is generated from pamsim.plant.PlantParams
 * (pamsim/fmi/rig_description.py), so every plant parameter reaches C under its Python
 * name. Units as in the Python API: angles [deg], pressures [MPa], torque [N m]; SI
 * inside.
 */
#ifndef PAMRIG_H
#define PAMRIG_H

#include <stddef.h>
#include <stdint.h>

#include <mujoco/mujoco.h>

#include "pamrig_params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes. */
enum {
    PAMRIG_OK = 0,
    PAMRIG_EPARAM = 1,    /* a parameter has a value it cannot take */
    PAMRIG_EINPUT = 2,    /* an input is not finite or outside its range */
    PAMRIG_ENOMEM = 3,    /* allocation failed */
    PAMRIG_EPHYSICS = 4,  /* MuJoCo warned or the state became non-finite */
    PAMRIG_ESTATE = 5     /* not initialised, or failed before */
};

/* Highest ADC resolution: the codes are held in 64-bit integers [bit]. */
#define PAMRIG_MAX_ADC_BITS 32

/* Everything a run needs besides the compiled model. */
typedef struct {
    pamrig_plant_params plant;  /* PlantParams, field by field */
    double p0_mpa;              /* nominal pressure of eq. 3 [MPa] */
    double ts;                  /* control period [s], a whole multiple of the model's step */
    int sensor_noise;           /* 1: potentiometer noise and ADC; 0: y = theta */
    unsigned long long seed;    /* seed of the noise generator */
} pamrig_config;

typedef struct {
    pamrig_config cfg;
    mjModel *m;                 /* borrowed */
    mjData *d;                  /* borrowed; stepped by mj_step */
    int nsub;                   /* physics steps per period */
    double v_per_deg, lsb, v_mid;
    long long code_max;
    /* state (Plant.reset) */
    unsigned long long k;
    double cmd[2];
    int failed;                 /* 1: not reset, or failed */
    uint64_t rng[4];
    int has_spare;
    double spare;
    const double *noise;        /* noise [V] given by the caller, or NULL */
    size_t n_noise, noise_i;
} pamrig;

/* Derive the constants of cfg for the compiled model m with its data d (both stay the
 * caller's; the model names pamsim's plugins, registered before it was loaded). The rig
 * holds nothing to release. On failure a message naming the value goes to msg. */
int pamrig_init(pamrig *r, const pamrig_config *cfg, mjModel *m, mjData *d, char *msg,
                size_t msg_len);

/* Plant.reset: at rest at theta0 [deg] with both muscles at P0 for all past time, the
 * hysteresis relaxed and the noise re-seeded; *y is the measured angle [deg]. */
int pamrig_reset(pamrig *r, double theta0_deg, double *y, char *msg, size_t msg_len);

/* Use noise[0..n) [V] for the next n measurements instead of the generator (the native
 * loop passes the Python plant's own draws); NULL switches back. */
void pamrig_use_noise(pamrig *r, const double *noise, size_t n);

/* Plant.step_pressures: both commanded pressures [MPa] and tau_ext [N m] for one
 * control period; *y is the measured angle after it [deg]. On PAMRIG_EINPUT nothing
 * changed; on PAMRIG_EPHYSICS the run is over (further steps return PAMRIG_ESTATE). */
int pamrig_step(pamrig *r, double p_a_mpa, double p_p_mpa, double tau_ext, double *y,
                char *msg, size_t msg_len);

/* Plant.step: dP split by eq. 3 with the run's P0, then pamrig_step. */
int pamrig_step_dp(pamrig *r, double dp_mpa, double tau_ext, double *y, char *msg,
                   size_t msg_len);

/* Plant.state now, indexed by PAMRIG_S_* (the order of pamsim.plant.STATE_KEYS). */
void pamrig_state(const pamrig *r, double state[PAMRIG_N_STATE]);

/* The state of a run that has not started: at rest at theta0 with both muscles at P0
 * and the hysteresis relaxed (the FMU's outputs before initialisation); the tensions
 * from the force law of the muscle plugin with the configuration's parameters. */
void pamrig_idle_state(const pamrig_config *cfg, double theta0_deg,
                       double state[PAMRIG_N_STATE]);

#ifdef __cplusplus
}
#endif

#endif /* PAMRIG_H */
