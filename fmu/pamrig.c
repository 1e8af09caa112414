/*
 * pamrig: the rig's terms beside MuJoCo, step for step as pamsim.plant.Plant (see
 * pamrig.h). Every expression keeps the operand order of the Python reference so that
 * the two agree to rounding; comments name the Python method each block mirrors.
 * Build without -ffast-math and with -ffp-contract=off (no fused multiply-add).
 *
 * To add a per-period term of the Python plant: give it its lines in
 * python_forces() (Plant._apply_python_forces) and its constants in pamrig_init()
 * (Plant.__init__); its parameters are already in pamrig_plant_params under their
 * PlantParams names. The equality tests fail until the mirror is there.
 */
#include "pamrig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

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

void pamrig_free(pamrig *r)
{
    if (r == NULL || r->release == NULL) return;
    if (r->cmds != NULL) r->release(r->cmds);
    if (r->history != NULL) r->release(r->history);
    r->cmds = NULL;
    r->history = NULL;
}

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
    if (p->n_hysteresis_weights < 1 || p->n_hysteresis_weights > PAMRIG_MAX_ELEMENTS
        || p->n_hysteresis_preslip_m != p->n_hysteresis_weights) {
        SAY(msg, len, "hysteresis_weights (%d) and hysteresis_preslip_m (%d) must have one "
            "entry per element, at most %d", p->n_hysteresis_weights,
            p->n_hysteresis_preslip_m, PAMRIG_MAX_ELEMENTS);
        return PAMRIG_EPARAM;
    }
    return PAMRIG_OK;
}

/* Plant.__init__: the delay in physics steps as MuJoCo's zero-order-held history applies
 * it, whole control periods and the physics steps of the period before it arrives */
static int split_delay(pamrig *r, double delay, double dt, char *msg, size_t len)
{
    double n_delay = floor(delay / dt + 0.5), diff = fabs(n_delay * dt - delay);
    double scale = fabs(n_delay * dt) > fabs(delay) ? fabs(n_delay * dt) : fabs(delay);
    if (!(diff <= 1e-9 * scale || diff <= 1e-12)) {
        SAY(msg, len, "transport_delay_s=%.17g s is not a whole number of physics steps of "
            "%.17g s", delay, dt);
        return PAMRIG_EPARAM;
    }
    r->delay_whole = (long)n_delay / r->nsub;
    r->delay_first = (int)((long)n_delay % r->nsub);
    return PAMRIG_OK;
}

/* Plant.__init__, PlantParams.slip_per_pa and MaxwellSlip.__init__: the terms a step
 * reads, derived once from the configuration */
static int derive_terms(pamrig *r, char *msg, size_t len)
{
    const pamrig_plant_params *p = &r->cfg.plant;
    const pamrig_force *f = &r->cfg.force;
    int i;
    r->nsub = (int)floor(r->cfg.ts / r->m->opt.timestep + 0.5);
    r->radius = p->pulley_radius_m;
    r->b_per_pa = p->muscle_damping_ns_per_m_mpa / PAMRIG_MPA;
    r->slip_per_pa = p->hysteresis_frac * p->hysteresis_scale * f->area_m2;
    r->k_ret = p->return_stiffness_nm_per_rad;
    r->linear_spring = isinf(p->return_saturation_deg);
    r->theta_sat = r->linear_spring ? 0.0 : p->return_saturation_deg * PAMRIG_DEG;
    r->k_lin = p->return_linear_share * r->k_ret;
    r->k_sat = r->k_ret - r->k_lin;
    r->tanh_f = p->tanh_friction_nm;
    r->c_visc = p->joint_damping_nms_per_rad;
    r->tanh_inv_w = 1.0 / p->tanh_friction_rate_rad_s;
    r->tau[0] = p->valve_tau_fill_s;
    r->tau[1] = p->valve_tau_exhaust_s;
    r->delay_periods = p->transport_delay_s / r->cfg.ts;
    r->ring = (long)ceil(r->delay_periods) + 2;
    if (r->ring < 2) r->ring = 2;
    r->v_per_deg = p->pot_excitation_v / p->pot_travel_deg;
    r->lsb = 2.0 * p->adc_range_v / ldexp(1.0, p->adc_bits);
    r->code_max = (1LL << (p->adc_bits - 1)) - 1;
    r->v_mid = 0.5 * p->pot_excitation_v;
    r->n_slip = p->n_hysteresis_weights;
    for (i = 0; i < r->n_slip; i++) {
        r->w[i] = p->hysteresis_weights[i];
        r->inv_delta[i] = 1.0 / p->hysteresis_preslip_m[i];
    }
    return split_delay(r, p->transport_delay_s, r->m->opt.timestep, msg, len);
}

/* the command ring of the dead time and a buffer as long as MuJoCo's longest history */
static int allocate(pamrig *r, char *msg, size_t len)
{
    long n_hist = 1;
    int i;
    for (i = 0; i < r->m->nu; i++) {
        if (r->m->actuator_history[2 * i] > n_hist) n_hist = r->m->actuator_history[2 * i];
    }
    r->cmds = (double *)r->alloc((size_t)(2 * r->ring), sizeof(double));
    r->history = (double *)r->alloc((size_t)n_hist, sizeof(double));
    if (r->cmds == NULL || r->history == NULL) {
        pamrig_free(r);
        SAY(msg, len, "out of memory for the command ring (%ld periods)", r->ring);
        return PAMRIG_ENOMEM;
    }
    return PAMRIG_OK;
}

int pamrig_init(pamrig *r, const pamrig_config *cfg, mjModel *m, mjData *d,
                pamrig_calloc_fn alloc, pamrig_free_fn release, char *msg, size_t len)
{
    int rc;
    memset(r, 0, sizeof(*r));
    if (cfg == NULL || m == NULL || d == NULL || alloc == NULL || release == NULL) {
        SAY(msg, len, "pamrig_init needs a configuration, a model, its data and an allocator");
        return PAMRIG_EPARAM;
    }
    rc = check_config(cfg, m, msg, len);
    if (rc != PAMRIG_OK) return rc;
    r->cfg = *cfg;
    r->m = m;
    r->d = d;
    r->alloc = alloc;
    r->release = release;
    rc = derive_terms(r, msg, len);
    if (rc == PAMRIG_OK) rc = allocate(r, msg, len);
    if (rc != PAMRIG_OK) return rc;
    r->failed = 1;  /* until the first reset */
    return PAMRIG_OK;
}

void pamrig_use_noise(pamrig *r, const double *noise, size_t n)
{
    r->noise = noise;
    r->n_noise = noise != NULL ? n : 0;
    r->noise_i = 0;
}

/* ------------------------------------------------------------- the terms -- */

/* MaxwellSlip.update: advance muscle i by a length change dy [m]; sum w_i z_i */
static double slip_update(pamrig *r, int muscle, double dy)
{
    double *z = r->z[muscle];
    double wz = 0.0;
    int i;
    for (i = 0; i < r->n_slip; i++) {
        double zi = z[i] + dy * r->inv_delta[i];
        if (zi > 1.0) {
            zi = 1.0;
        } else if (zi < -1.0) {
            zi = -1.0;
        }
        z[i] = zi;
        wz += r->w[i] * zi;
    }
    r->wz[muscle] = wz;
    return wz;
}

/* ForceCoeffs.k_of: k(P) [-] */
static double k_of(const pamrig_force *f, double p_pa)
{
    if (f->k_rise == 0.0) return f->k;
    return f->k + f->k_rise * exp(-p_pa / f->k_pressure_pa);
}

/* ForceCoeffs.c: c(y, P) [-] */
static double c_of(const pamrig_force *f, double y_m, double p_pa)
{
    double s = 1.0 - k_of(f, p_pa) * (f->y0_m - y_m) / f->y0_m;
    return f->a * s * s - f->b;
}

/* ForceCoeffs.tangent: c, dc/dy [1/m] and dc/dP [1/Pa] in one pass */
static void tangent(const pamrig_force *f, double y_m, double p_pa, double *c, double *dc,
                    double *cp)
{
    double eps = (f->y0_m - y_m) / f->y0_m;
    double k, dk, s;
    if (f->k_rise == 0.0) {
        k = f->k;
        dk = 0.0;
    } else {
        double decay = exp(-p_pa / f->k_pressure_pa);
        k = f->k + f->k_rise * decay;
        dk = f->k_rise * decay / f->k_pressure_pa;
    }
    s = 1.0 - k * eps;
    *c = f->a * s * s - f->b;
    *dc = 2.0 * f->a * k * s / f->y0_m;
    *cp = 2.0 * f->a * s * eps * dk;
}

/* Plant._set_gain: actuator i's affine gain and bias, the tangent of the tension
 * A0 P c(y, P) in length and pressure at (y_m, p_pa), the slip elements' tension per
 * pascal and the muscle's damping */
static void set_gain(pamrig *r, int i, double y_m, double p_pa, double slip)
{
    const pamrig_force *f = &r->cfg.force;
    double *g = &r->m->actuator_gainprm[i * mjNGAIN];
    double *h = &r->m->actuator_biasprm[i * mjNBIAS];
    double c, dc, cp;
    tangent(f, y_m, p_pa, &c, &dc, &cp);
    g[0] = -f->area_m2 * (c + cp * p_pa - dc * (y_m + r->cable[i])) - slip;
    g[1] = -f->area_m2 * dc;
    g[2] = -r->b_per_pa;
    h[0] = f->area_m2 * cp * p_pa * p_pa;
}

/* Plant._apply_python_forces: the muscles' gains, the spring's saturation and the
 * friction held over the coming period (qfrc_applied), the spring's and the friction's
 * tangents; plus the external torque. */
static void python_forces(pamrig *r, const double act[2])
{
    mjModel *m = r->m;
    mjData *d = r->d;
    const pamrig_force *f = &r->cfg.force;
    double theta = d->qpos[0];
    double r_theta = r->radius * theta;
    double pa = act[0], pp = act[1];
    /* eq. 1 (see Plant.muscle_lengths); tension, braid friction and damping in the gain */
    double dya = r_theta, dyp = -r_theta;
    double tau, c_joint;
    set_gain(r, 0, f->yn_m + dya, pa, slip_update(r, 0, dya - r->y_prev[0]) * r->slip_per_pa);
    set_gain(r, 1, f->yn_m + dyp, pp, slip_update(r, 1, dyp - r->y_prev[1]) * r->slip_per_pa);
    r->y_prev[0] = dya;
    r->y_prev[1] = dyp;
    tau = 0.0;
    /* return spring: native tangent stiffness about theta_k plus the constant offset */
    if (r->linear_spring) {
        m->jnt_stiffness[0] = r->k_ret;
        m->qpos_spring[0] = 0.0;
    } else {
        double x = theta / r->theta_sat;
        double c = cosh(x);
        m->jnt_stiffness[0] = r->k_lin + r->k_sat / (c * c);
        m->qpos_spring[0] = theta;
        tau -= r->k_lin * theta + r->k_sat * r->theta_sat * tanh(x);
    }
    /* joint damping: the viscous part; with the regularised friction F tanh(omega /
     * omega_s) its tangent at the current velocity is added (integrated implicitly, like
     * the spring's tangent stiffness) and the constant remainder held in qfrc_applied */
    c_joint = r->c_visc;
    if (r->tanh_f != 0.0) {
        double w = d->qvel[0];
        double x = w * r->tanh_inv_w;
        double c = cosh(x);
        double c_tan = r->tanh_f * r->tanh_inv_w / (c * c);
        c_joint += c_tan;
        tau -= r->tanh_f * tanh(x) - c_tan * w;
    }
    m->dof_damping[0] = c_joint;
    d->qfrc_applied[0] = tau + r->tau_ext;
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
    double lo, hi, p0, act[2];
    long i, j;
    if (r->cmds == NULL) return PAMRIG_ESTATE;
    lo = m->jnt_range[0] / PAMRIG_DEG;
    hi = m->jnt_range[1] / PAMRIG_DEG;
    if (!(lo <= theta0_deg && theta0_deg <= hi)) {
        SAY(msg, len, "theta0 must be within the joint range [%g, %g] deg, got %.17g", lo, hi,
            theta0_deg);
        return PAMRIG_EPARAM;
    }
    mj_resetData(m, d);
    p0 = r->cfg.p0_mpa * PAMRIG_MPA;
    d->qpos[0] = theta0_deg * PAMRIG_DEG;
    for (i = 0; i < m->nu; i++) d->ctrl[i] = p0;
    for (i = 0; i < m->na; i++) d->act[i] = p0;
    for (i = 0; i < 2; i++) {
        long n = m->actuator_history[2 * i];
        if (n) {
            for (j = 0; j < n; j++) r->history[j] = p0;
            mj_initCtrlHistory(m, d, (int)i, NULL, r->history);
        }
        m->actuator_dynprm[i * mjNDYN] = r->tau[0];
        r->dyn_state[i] = 0;
    }
    r->tau_ext = 0.0;
    mj_forward(m, d);
    r->y_prev[0] = r->radius * d->qpos[0];  /* length changes from y_N (eq. 1) */
    r->y_prev[1] = -r->y_prev[0];
    /* the tendons follow eq. 1 exactly: the cable is tendon length less muscle length */
    r->cable[0] = d->ten_length[0] - (r->cfg.force.yn_m + r->y_prev[0]);
    r->cable[1] = d->ten_length[1] - (r->cfg.force.yn_m - r->y_prev[0]);
    memset(r->z, 0, sizeof(r->z));
    r->wz[0] = r->wz[1] = 0.0;
    act[0] = d->act[0];
    act[1] = d->act[1];
    python_forces(r, act);
    for (i = 0; i < 2 * r->ring; i++) r->cmds[i] = r->cfg.p0_mpa;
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
    if (r->failed || r->cmds == NULL) {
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

/* Plant._step_part: n physics steps with the valves driven towards cmd [MPa] */
static void step_part(pamrig *r, int n, const double cmd[2])
{
    mjModel *m = r->m;
    mjData *d = r->d;
    double act[2];
    int i;
    act[0] = d->act[0];
    act[1] = d->act[1];
    for (i = 0; i < 2; i++) {
        int s = cmd[i] * PAMRIG_MPA >= act[i] ? 0 : 1;  /* fill or exhaust */
        if (s != r->dyn_state[i]) {
            m->actuator_dynprm[i * mjNDYN] = r->tau[s];
            r->dyn_state[i] = s;
        }
    }
    for (i = 0; i < n; i++) mj_step(m, d);
}

/* a command of the ring: the one of period j, or P0 before the first */
static const double *command(const pamrig *r, long long j, const double p0[2])
{
    return j >= 0 ? &r->cmds[2 * (long)(j % r->ring)] : p0;
}

int pamrig_step(pamrig *r, double p_a, double p_p, double tau_ext, double *y, char *msg,
                size_t len)
{
    mjData *d = r->d;
    double p0[2], act[2];
    long long k = (long long)r->k, j;
    long slot;
    int rc = check_step(r, p_a, p_p, tau_ext, msg, len);
    if (rc != PAMRIG_OK) return rc;
    /* Plant.step_pressures */
    r->tau_ext = tau_ext;
    r->cmd[0] = p_a;
    r->cmd[1] = p_p;
    slot = (long)(k % r->ring);
    r->cmds[2 * slot] = p_a;
    r->cmds[2 * slot + 1] = p_p;
    d->ctrl[0] = p_a * PAMRIG_MPA;
    d->ctrl[1] = p_p * PAMRIG_MPA;
    /* the valve's command changes where the delayed command arrives, delay_first physics
     * steps into the period; each part of the period fills or exhausts by its own
     * command (the lag never changes direction inside a part: its command is fixed) */
    j = k - r->delay_whole;
    p0[0] = p0[1] = r->cfg.p0_mpa;
    act[0] = d->act[0];
    act[1] = d->act[1];
    python_forces(r, act);
    if (r->delay_first) step_part(r, r->delay_first, j >= 1 ? command(r, j - 1, p0) : p0);
    if (r->nsub - r->delay_first) step_part(r, r->nsub - r->delay_first, command(r, j, p0));
    r->k = (unsigned long long)(k + 1);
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

/* Plant.state's tension: A0 P c(y, P) plus the slip elements', never negative [N] */
static double tension(const pamrig_force *f, double p_pa, double y_m, double slip)
{
    double x = f->area_m2 * p_pa * c_of(f, y_m, p_pa) + slip;
    return 0.0 > x ? 0.0 : x;
}

/* Plant.state from an angle, the pressures and the slip elements' sum w z */
static void fill_state(const pamrig_config *cfg, double theta, double omega,
                       const double cmd[2], const double act[2], const double wz[2],
                       double slip_per_pa, double s[PAMRIG_N_STATE])
{
    const pamrig_force *f = &cfg->force;
    double r_theta = cfg->plant.pulley_radius_m * theta;
    double y_a = f->yn_m + r_theta, y_p = f->yn_m - r_theta;
    int i;
    for (i = 0; i < PAMRIG_N_STATE; i++) s[i] = NAN;  /* a state key not mirrored here */
    s[PAMRIG_S_theta_deg] = theta / PAMRIG_DEG;
    s[PAMRIG_S_omega_deg_s] = omega / PAMRIG_DEG;
    s[PAMRIG_S_p_a_cmd_mpa] = cmd[0];
    s[PAMRIG_S_p_p_cmd_mpa] = cmd[1];
    s[PAMRIG_S_p_a_mpa] = act[0] / PAMRIG_MPA;
    s[PAMRIG_S_p_p_mpa] = act[1] / PAMRIG_MPA;
    /* MaxwellSlip.tension: slip_per_pa P sum w z */
    s[PAMRIG_S_f_a_n] = tension(f, act[0], y_a, slip_per_pa * act[0] * wz[0]);
    s[PAMRIG_S_f_p_n] = tension(f, act[1], y_p, slip_per_pa * act[1] * wz[1]);
    s[PAMRIG_S_l_a_m] = y_a;
    s[PAMRIG_S_l_p_m] = y_p;
}

void pamrig_state(const pamrig *r, double state[PAMRIG_N_STATE])
{
    double act[2];
    act[0] = r->d->act[0];
    act[1] = r->d->act[1];
    fill_state(&r->cfg, r->d->qpos[0], r->d->qvel[0], r->cmd, act, r->wz, r->slip_per_pa,
               state);
}

void pamrig_idle_state(const pamrig_config *cfg, double theta0_deg,
                       double state[PAMRIG_N_STATE])
{
    double p[2], act[2], wz[2] = {0.0, 0.0};
    p[0] = p[1] = cfg->p0_mpa;
    act[0] = act[1] = cfg->p0_mpa * PAMRIG_MPA;
    fill_state(cfg, theta0_deg * PAMRIG_DEG, 0.0, p, act, wz, 0.0, state);
}
