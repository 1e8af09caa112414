/*
 * pamrig: the rig's host side around mj_step, step for step as pamsim.plant.Plant (see
 * pamrig.h). The physics is the model's: its plugins (mjcf/plugin/pam.c) run inside
 * mj_step. Build without -ffast-math and with -ffp-contract=off.
 */
#include "pamrig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pam.h"

/* MuJoCo's warnings by mjtWarning index, as pamsim.plant.Plant names them. */
static const char *const WARNING_NAMES[mjNWARNING] = {
    "mjWARN_INERTIA", "mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL", "mjWARN_BADQPOS",
    "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_BADCTRL"};

#define SAY(msg, len, ...)                                          \
    do {                                                            \
        if ((msg) != NULL && (len) > 0) snprintf((msg), (len), __VA_ARGS__); \
    } while (0)

/* ----------------------------------------------------------- noise generator -- */
/* xoshiro256** (Blackman and Vigna 2018) seeded through splitmix64, and Box-Muller:
 * standard normal deviates, reproducible per seed. */

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static uint64_t next_u64(uint64_t s[4])
{
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

static void seed_rng(pamrig *r)
{
    uint64_t x = (uint64_t)r->cfg.seed;
    int i;
    for (i = 0; i < 4; i++) r->rng[i] = splitmix64(&x);
    r->has_spare = 0;
}

/* uniform in (0, 1] with 53 random bits */
static double uniform(pamrig *r)
{
    return (double)((next_u64(r->rng) >> 11) + 1) * (1.0 / 9007199254740992.0);
}

static double gauss(pamrig *r)
{
    const double two_pi = 6.283185307179586;
    double rad, phi;
    if (r->has_spare) {
        r->has_spare = 0;
        return r->spare;
    }
    rad = sqrt(-2.0 * log(uniform(r)));
    phi = two_pi * uniform(r);
    r->spare = rad * sin(phi);
    r->has_spare = 1;
    return rad * cos(phi);
}

/* ------------------------------------------------------------------- set-up -- */

static int check_config(const pamrig_config *cfg, const mjModel *m, char *msg, size_t len)
{
    const pamrig_plant_params *p = &cfg->plant;
    double dt = m->opt.timestep, ratio;
    if (m->nu != 2 || m->na != 2 || m->njnt < 1) {
        SAY(msg, len, "the model must have the rig's joint and two actuators with one "
            "activation each, got njnt=%ld, nu=%ld, na=%ld", (long)m->njnt, (long)m->nu,
            (long)m->na);
        return PAMRIG_EPARAM;
    }
    ratio = cfg->ts / dt;
    if (!(isfinite(cfg->ts) && cfg->ts > 0.0 && ratio >= 0.5
          && fabs(floor(ratio + 0.5) * dt - cfg->ts) <= 1e-9 * cfg->ts)) {
        SAY(msg, len, "ts must be a whole multiple of the model's physics step %.17g s, got "
            "%.17g s", dt, cfg->ts);
        return PAMRIG_EPARAM;
    }
    if (!(isfinite(cfg->p0_mpa) && cfg->p0_mpa >= 0.0 && cfg->p0_mpa <= p->p_max_mpa)) {
        SAY(msg, len, "P0 must be within the valve's range [0, %.17g] MPa, got %.17g",
            p->p_max_mpa, cfg->p0_mpa);
        return PAMRIG_EPARAM;
    }
    if (p->adc_bits < 1 || p->adc_bits > PAMRIG_MAX_ADC_BITS) {
        SAY(msg, len, "adc_bits must be in [1, %d], got %d", PAMRIG_MAX_ADC_BITS, p->adc_bits);
        return PAMRIG_EPARAM;
    }
    return PAMRIG_OK;
}

int pamrig_init(pamrig *r, const pamrig_config *cfg, mjModel *m, mjData *d, char *msg,
                size_t len)
{
    const pamrig_plant_params *p;
    int rc;
    memset(r, 0, sizeof(*r));
    if (cfg == NULL || m == NULL || d == NULL) {
        SAY(msg, len, "pamrig_init needs a configuration, a model and its data");
        return PAMRIG_EPARAM;
    }
    rc = check_config(cfg, m, msg, len);
    if (rc != PAMRIG_OK) return rc;
    r->cfg = *cfg;
    r->m = m;
    r->d = d;
    p = &r->cfg.plant;
    r->nsub = (int)floor(cfg->ts / m->opt.timestep + 0.5);
    r->v_per_deg = p->pot_excitation_v / p->pot_travel_deg;
    r->lsb = 2.0 * p->adc_range_v / ldexp(1.0, p->adc_bits);
    r->code_max = (1LL << (p->adc_bits - 1)) - 1;
    r->v_mid = 0.5 * p->pot_excitation_v;
    r->failed = 1;  /* until the first reset */
    return PAMRIG_OK;
}

void pamrig_use_noise(pamrig *r, const double *noise, size_t n)
{
    r->noise = noise;
    r->n_noise = noise != NULL ? n : 0;
    r->noise_i = 0;
}

/* Plant.measure: the potentiometer through the DAQ's ADC [deg] */
static double measure(pamrig *r)
{
    double theta = r->d->qpos[0] / PAMRIG_DEG;
    double noise, v, code;
    if (!r->cfg.sensor_noise) return theta;
    if (r->noise != NULL && r->noise_i < r->n_noise) {
        noise = r->noise[r->noise_i++];
    } else {
        noise = gauss(r) * r->cfg.plant.adc_noise_v;
    }
    v = r->v_mid + theta * r->v_per_deg + noise;
    code = nearbyint(v / r->lsb);  /* round half to even, as Python's round */
    if (code > (double)r->code_max) {
        code = (double)r->code_max;
    } else if (code < (double)(-r->code_max - 1)) {
        code = (double)(-r->code_max - 1);
    }
    return (code * r->lsb - r->v_mid) / r->v_per_deg;
}

/* ---------------------------------------------------------------- the run -- */

int pamrig_reset(pamrig *r, double theta0_deg, double *y, char *msg, size_t len)
{
    mjModel *m = r->m;
    mjData *d = r->d;
    double lo, hi, p0;
    long i;
    if (m == NULL || d == NULL) return PAMRIG_ESTATE;  /* never initialised */
    lo = m->jnt_range[0] / PAMRIG_DEG;
    hi = m->jnt_range[1] / PAMRIG_DEG;
    if (!(lo <= theta0_deg && theta0_deg <= hi)) {
        SAY(msg, len, "theta0 must be within the joint range [%g, %g] deg, got %.17g", lo, hi,
            theta0_deg);
        return PAMRIG_EPARAM;
    }
    /* the Python plant's _rest: at rest, both muscles at P0 (the valves hold it until
     * the first command has come through the delay) */
    mj_resetData(m, d);
    p0 = r->cfg.p0_mpa * PAMRIG_MPA;
    d->qpos[0] = theta0_deg * PAMRIG_DEG;
    for (i = 0; i < m->nu; i++) d->ctrl[i] = p0;
    for (i = 0; i < m->na; i++) d->act[i] = p0;
    mj_forward(m, d);
    r->cmd[0] = r->cmd[1] = r->cfg.p0_mpa;
    r->k = 0;
    r->failed = 0;
    seed_rng(r);
    r->noise = NULL;
    r->n_noise = r->noise_i = 0;
    *y = measure(r);
    return PAMRIG_OK;
}

static int check_step(pamrig *r, double p_a, double p_p, double tau_ext, char *msg, size_t len)
{
    double p_max = r->cfg.plant.p_max_mpa;
    if (r->failed) {
        SAY(msg, len, "the run has failed or was never reset; reset it first");
        return PAMRIG_ESTATE;
    }
    if (!(0.0 <= p_a && p_a <= p_max) || !(0.0 <= p_p && p_p <= p_max)) {
        SAY(msg, len, "pressures must be within the valve's range [0, %.17g] MPa, got "
            "P_A = %.17g, P_P = %.17g", p_max, p_a, p_p);
        return PAMRIG_EINPUT;
    }
    if (!isfinite(tau_ext)) {
        SAY(msg, len, "tau_ext must be a finite number N m, got %g", tau_ext);
        return PAMRIG_EINPUT;
    }
    return PAMRIG_OK;
}

static int check_physics(pamrig *r, char *msg, size_t len)
{
    const mjData *d = r->d;
    double t = (double)r->k * r->cfg.ts;
    int i;
    for (i = 0; i < mjNWARNING; i++) {
        if (d->warning[i].number) {
            r->failed = 1;
            SAY(msg, len, "MuJoCo warning %s at t = %.3f s (count %d, info %d)",
                WARNING_NAMES[i], t, d->warning[i].number, d->warning[i].lastinfo);
            return PAMRIG_EPHYSICS;
        }
    }
    if (!(isfinite(d->qpos[0]) && isfinite(d->qvel[0]))) {
        r->failed = 1;
        SAY(msg, len, "non-finite state at t = %.3f s: qpos=%g, qvel=%g", t, d->qpos[0],
            d->qvel[0]);
        return PAMRIG_EPHYSICS;
    }
    return PAMRIG_OK;
}

int pamrig_step(pamrig *r, double p_a, double p_p, double tau_ext, double *y, char *msg,
                size_t len)
{
    mjData *d = r->d;
    int i, rc = check_step(r, p_a, p_p, tau_ext, msg, len);
    if (rc != PAMRIG_OK) return rc;
    /* Plant.step_pressures */
    d->qfrc_applied[0] = tau_ext;
    r->cmd[0] = p_a;
    r->cmd[1] = p_p;
    d->ctrl[0] = p_a * PAMRIG_MPA;
    d->ctrl[1] = p_p * PAMRIG_MPA;
    for (i = 0; i < r->nsub; i++) mj_step(r->m, d);
    r->k++;
    rc = check_physics(r, msg, len);
    if (rc != PAMRIG_OK) return rc;
    *y = measure(r);
    return PAMRIG_OK;
}

/* Eq. 3, pamsim.pressure.split: min(max(x, 0), p_max). pamctl_split is the same; the rig
 * FMU is built without the controller core, so it keeps its own. */
static void pamrig_split(double dp, double p0, double p_max, double *p_a, double *p_p)
{
    double a = p0 - dp, p = p0 + dp;
    if (0.0 > a) a = 0.0;
    if (p_max < a) a = p_max;
    if (0.0 > p) p = 0.0;
    if (p_max < p) p = p_max;
    *p_a = a;
    *p_p = p;
}

int pamrig_step_dp(pamrig *r, double dp, double tau_ext, double *y, char *msg, size_t len)
{
    double p_a, p_p;
    if (!isfinite(dp)) {
        SAY(msg, len, "dP must be a finite number MPa, got %g", dp);
        return PAMRIG_EINPUT;
    }
    pamrig_split(dp, r->cfg.p0_mpa, r->cfg.plant.p_max_mpa, &p_a, &p_p);
    return pamrig_step(r, p_a, p_p, tau_ext, y, msg, len);
}

/* ---------------------------------------------------------------- outputs -- */

/* Plant.state from an angle, the commands, the pressures and the muscles' tensions */
static void fill_state(const pamrig_config *cfg, double theta, double omega,
                       const double cmd[2], const double act[2], const double force[2],
                       double s[PAMRIG_N_STATE])
{
    double r_theta = cfg->plant.pulley_radius_m * theta, yn = cfg->plant.nominal_length_m;
    int i;
    for (i = 0; i < PAMRIG_N_STATE; i++) s[i] = NAN;  /* a state key not mirrored here */
    s[PAMRIG_S_theta_deg] = theta / PAMRIG_DEG;
    s[PAMRIG_S_omega_deg_s] = omega / PAMRIG_DEG;
    s[PAMRIG_S_p_a_cmd_mpa] = cmd[0];
    s[PAMRIG_S_p_p_cmd_mpa] = cmd[1];
    s[PAMRIG_S_p_a_mpa] = act[0] / PAMRIG_MPA;
    s[PAMRIG_S_p_p_mpa] = act[1] / PAMRIG_MPA;
    s[PAMRIG_S_f_a_n] = force[0];
    s[PAMRIG_S_f_p_n] = force[1];
    s[PAMRIG_S_l_a_m] = yn + r_theta;
    s[PAMRIG_S_l_p_m] = yn - r_theta;
}

void pamrig_state(const pamrig *r, double state[PAMRIG_N_STATE])
{
    const mjData *d = r->d;
    double act[2], force[2];
    act[0] = d->act[0];
    act[1] = d->act[1];
    force[0] = -d->actuator_force[0];  /* the muscles' tensions over the last step */
    force[1] = -d->actuator_force[1];
    fill_state(&r->cfg, d->qpos[0], d->qvel[0], r->cmd, act, force, state);
}

void pamrig_idle_state(const pamrig_config *cfg, double theta0_deg,
                       double state[PAMRIG_N_STATE])
{
    const pamrig_plant_params *p = &cfg->plant;
    pamsim_muscle_law law;
    double cmd[2], act[2], force[2], r_theta = p->pulley_radius_m * theta0_deg * PAMRIG_DEG;
    int i;
    cmd[0] = cmd[1] = cfg->p0_mpa;
    act[0] = act[1] = cfg->p0_mpa * PAMRIG_MPA;
    pamsim_muscle_law_init(&law, p->muscle_diameter_m, p->braid_angle_deg, p->tondu_k,
                           p->tondu_k_rise, p->tondu_k_pressure_mpa, p->deflated_length_m,
                           p->nominal_length_m);
    for (i = 0; i < 2; i++) {
        double t = pamsim_tondu_tension(&law, p->nominal_length_m + (i ? -r_theta : r_theta),
                                        act[i]);
        force[i] = t > 0.0 ? t : 0.0;
    }
    fill_state(cfg, theta0_deg * PAMRIG_DEG, 0.0, cmd, act, force, state);
}
