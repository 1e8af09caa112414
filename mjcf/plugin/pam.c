/*
 * pamsim's MuJoCo engine plugins: the pneumatic artificial muscles of the rig and the
 * joint terms MuJoCo has no element for. This file is the only implementation of these
 * terms: the Python plant, the native closed loop, PAMRig.fmu and MuJoCo's own viewer
 * all step a model that names these plugins (mjcf/rig.xml).
 *
 * pamsim.muscle (actuator, one instance for any number of muscle actuators, one
 * activation each: the muscle's pressure [Pa]):
 *   valve    the command, delayed by the actuator's own `delay` (MuJoCo's history
 *            buffer; until the first command has come through, the valve holds the
 *            pressure: at rest for all past time), clamped to ctrlrange, fills the
 *            muscle through a first-order lag
 *            with valve_tau_fill_s, or exhausts it with valve_tau_exhaust_s when it is
 *            below the pressure; the lag is integrated exactly over each physics step
 *            for the step's command (act_dot chosen so that MuJoCo's Euler step lands
 *            on the exact solution);
 *   force    Tondu and Lopez (IEEE Control Systems 20(2), 2000) with a pressure-
 *            dependent k: T = A0 P (a (1 - k(P) eps)^2 - b), eps = (y0 - y) / y0,
 *            a = 3 / tan^2 alpha0, b = 1 / sin^2 alpha0, k(P) = k + k_rise exp(-P / P_k);
 *            the muscle length is y = y_N + (L - L0) with L the tendon's length and L0
 *            its length at qpos0 (eq. 1 of the paper);
 *   braid    Maxwell-slip hysteresis (Vo-Minh et al. 2011): elements of pre-slip travel
 *   friction delta_i slip at w_i h A0 P; their tension h A0 P sum w_i z_i, with the
 *            normalised deflections z_i in [-1, 1] in the plugin state;
 *   damping  b P dy/dt, the muscle's own viscous damping, proportional to its pressure.
 *   The whole tension is clamped at zero (a slack muscle neither pulls, rubs nor
 *   damps) and applied along the tendon as a pull (negative actuator force).
 *
 * pamsim.joint (passive, one instance per joint it names):
 *   the return spring S = K (s theta + (1 - s) theta_s tanh(theta / theta_s)) and the
 *   regularised Coulomb friction F tanh(omega / omega_s) of the braid and bearing, in
 *   qfrc_passive. The joint's viscous damping is MuJoCo's own `damping`.
 *
 * Every parameter is a config attribute named as the field of pamsim.plant.PlantParams
 * it comes from; docs/plant.md gives each value and its source.
 *
 * Plugin state (mj_getState/mj_setState with mjSTATE_PLUGIN, mj_resetData, mj_copyData
 * restore it exactly): per muscle actuator, the slip elements' z_i, the muscle length at
 * the last committed step and a flag saying it is set. compute() is a pure function of
 * the state; advance() commits the step.
 *
 * Built as a plugin library (registered when loaded, mj_loadPluginLibrary), or compiled
 * into a host with PAMSIM_PLUGIN_NO_LIB_INIT, which then calls pamsim_register_plugins.
 * Registration skips a name that is already registered, so a process may hold both.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mjplugin.h>
#include <mujoco/mujoco.h>

#include "pam.h"

#define STR2(x) #x
#define STR(x) STR2(x)

/* Read by pamsim before it loads this library: the MuJoCo it was compiled against. */
#if defined(__GNUC__)
__attribute__((used))
#endif
const char pamsim_plugin_version_tag[] =
    "pamsim-plugin mujoco=" STR(mjVERSION_HEADER) " abi=" STR(PAMSIM_PLUGIN_ABI) ";";

#define MPA 1.0e6
#define DEG (3.14159265358979323846 / 180.0)

/* ------------------------------------------------------------ attributes -- */

static const char *const MUSCLE_ATTRS[] = {
    "muscle_diameter_m", "braid_angle_deg", "tondu_k", "tondu_k_rise",
    "tondu_k_pressure_mpa", "deflated_length_m", "nominal_length_m",
    "valve_tau_fill_s", "valve_tau_exhaust_s", "hysteresis_frac", "hysteresis_scale",
    "hysteresis_weights", "hysteresis_preslip_m", "muscle_damping_ns_per_m_mpa"};
#define N_MUSCLE_ATTRS ((int)(sizeof(MUSCLE_ATTRS) / sizeof(MUSCLE_ATTRS[0])))

static const char *const JOINT_ATTRS[] = {
    "joint", "return_stiffness_nm_per_rad", "return_linear_share", "return_saturation_deg",
    "tanh_friction_nm", "tanh_friction_rate_rad_s"};
#define N_JOINT_ATTRS ((int)(sizeof(JOINT_ATTRS) / sizeof(JOINT_ATTRS[0])))

/* One number; 0 and a warning naming the attribute when it is missing or not finite. */
static int read_number(const mjModel *m, int instance, const char *key, double *out)
{
    const char *s = mj_getPluginConfig(m, instance, key);
    char *end = NULL;
    double v;
    if (s == NULL || s[0] == '\0') {
        mju_warning("pamsim plugin: config attribute '%s' is missing", key);
        return 0;
    }
    v = strtod(s, &end);
    while (end != NULL && (*end == ' ' || *end == '\t' || *end == '\n')) end++;
    if (end == s || (end != NULL && *end != '\0') || !isfinite(v)) {
        mju_warning("pamsim plugin: config attribute '%s' must be a finite number, got "
                    "'%s'", key, s);
        return 0;
    }
    *out = v;
    return 1;
}

/* A list of up to max numbers separated by spaces; the count in *n. */
static int read_list(const mjModel *m, int instance, const char *key, double *out, int max,
                     int *n)
{
    const char *s = mj_getPluginConfig(m, instance, key);
    const char *p = s;
    *n = 0;
    if (s == NULL || s[0] == '\0') {
        mju_warning("pamsim plugin: config attribute '%s' is missing", key);
        return 0;
    }
    while (*p) {
        char *end = NULL;
        double v;
        while (*p == ' ' || *p == '\t' || *p == '\n') p++;
        if (*p == '\0') break;
        v = strtod(p, &end);
        if (end == p || !isfinite(v) || *n == max) {
            mju_warning("pamsim plugin: config attribute '%s' must be at most %d finite "
                        "numbers, got '%s'", key, max, s);
            return 0;
        }
        out[(*n)++] = v;
        p = end;
    }
    return *n > 0;
}

static int positive(const char *key, double v)
{
    if (v > 0.0) return 1;
    mju_warning("pamsim plugin: config attribute '%s' must be > 0, got %g", key, v);
    return 0;
}

static int non_negative(const char *key, double v)
{
    if (v >= 0.0) return 1;
    mju_warning("pamsim plugin: config attribute '%s' must be >= 0, got %g", key, v);
    return 0;
}

/* An instance's block of derived constants copied into an mjData copy: the
 * destination keeps its own block when it has one (made by its init). */
static void copy_block(mjData *dest, const mjData *src, int instance, size_t size)
{
    void *block = (void *)dest->plugin_data[instance];
    if (block == NULL) block = calloc(1, size);
    if (block != NULL && src->plugin_data[instance]) {
        memcpy(block, (const void *)src->plugin_data[instance], size);
    }
    dest->plugin_data[instance] = (uintptr_t)block;
}

/* ---------------------------------------------------------------- muscles -- */

typedef struct {
    pamsim_muscle_law law;
    double tau_fill, tau_exhaust;
    int nact;                    /* actuators driven by this instance */
    int act[PAMSIM_MAX_MUSCLES];
} muscle_instance;

/* the state of one actuator: z_1..z_n, y at the last committed step, has_y */
static int muscle_state_size(const pamsim_muscle_law *law) { return law->n_slip + 2; }

static int count_actuators(const mjModel *m, int instance, int *ids)
{
    int i, n = 0;
    for (i = 0; i < m->nu; i++) {
        if (m->actuator_plugin[i] == instance) {
            if (n < PAMSIM_MAX_MUSCLES) ids[n] = i;
            n++;
        }
    }
    return n;
}

void pamsim_muscle_law_init(pamsim_muscle_law *law, double diameter_m, double braid_angle_deg,
                            double k, double k_rise, double k_pressure_mpa, double y0_m,
                            double yn_m)
{
    double t = tan(braid_angle_deg * DEG), s = sin(braid_angle_deg * DEG);
    law->area_m2 = 3.14159265358979323846 * diameter_m * diameter_m / 4.0;
    law->a = 3.0 / (t * t);
    law->b = 1.0 / (s * s);
    law->k = k;
    law->k_rise = k_rise;
    law->k_pressure_pa = k_pressure_mpa * MPA;
    law->y0_m = y0_m;
    law->yn_m = yn_m;
}

int pamsim_muscle_law_from_config(const mjModel *m, int instance, pamsim_muscle_law *law,
                                  double *tau_fill, double *tau_exhaust)
{
    double d, alpha, k, k_rise, k_p, y0, yn, h, scale, b, preslip[PAMSIM_MAX_ELEMENTS];
    int i, n_pre = 0, ok = 1;
    memset(law, 0, sizeof(*law));
    ok &= read_number(m, instance, "muscle_diameter_m", &d) && positive("muscle_diameter_m", d);
    ok &= read_number(m, instance, "braid_angle_deg", &alpha)
          && positive("braid_angle_deg", alpha);
    ok &= read_number(m, instance, "tondu_k", &k) && positive("tondu_k", k);
    ok &= read_number(m, instance, "tondu_k_rise", &k_rise) && non_negative("tondu_k_rise", k_rise);
    ok &= read_number(m, instance, "tondu_k_pressure_mpa", &k_p)
          && positive("tondu_k_pressure_mpa", k_p);
    ok &= read_number(m, instance, "deflated_length_m", &y0) && positive("deflated_length_m", y0);
    ok &= read_number(m, instance, "nominal_length_m", &yn) && positive("nominal_length_m", yn);
    ok &= read_number(m, instance, "valve_tau_fill_s", tau_fill)
          && positive("valve_tau_fill_s", *tau_fill);
    ok &= read_number(m, instance, "valve_tau_exhaust_s", tau_exhaust)
          && positive("valve_tau_exhaust_s", *tau_exhaust);
    ok &= read_number(m, instance, "hysteresis_frac", &h) && non_negative("hysteresis_frac", h);
    ok &= read_number(m, instance, "hysteresis_scale", &scale)
          && non_negative("hysteresis_scale", scale);
    ok &= read_number(m, instance, "muscle_damping_ns_per_m_mpa", &b)
          && non_negative("muscle_damping_ns_per_m_mpa", b);
    ok &= read_list(m, instance, "hysteresis_weights", law->w, PAMSIM_MAX_ELEMENTS, &law->n_slip);
    ok &= read_list(m, instance, "hysteresis_preslip_m", preslip, PAMSIM_MAX_ELEMENTS, &n_pre);
    if (!ok) return 0;
    if (n_pre != law->n_slip) {
        mju_warning("pamsim plugin: hysteresis_weights (%d) and hysteresis_preslip_m (%d) "
                    "must have one entry per element", law->n_slip, n_pre);
        return 0;
    }
    for (i = 0; i < n_pre; i++) {
        if (!positive("hysteresis_preslip_m", preslip[i])) return 0;
        law->inv_delta[i] = 1.0 / preslip[i];
    }
    pamsim_muscle_law_init(law, d, alpha, k, k_rise, k_p, y0, yn);
    law->slip_per_pa = h * scale * law->area_m2;
    law->b_per_pa = b / MPA;
    return 1;
}

double pamsim_tondu_tension(const pamsim_muscle_law *law, double y_m, double p_pa)
{
    double k = law->k + law->k_rise * exp(-p_pa / law->k_pressure_pa);
    double s = 1.0 - k * (law->y0_m - y_m) / law->y0_m;
    return law->area_m2 * p_pa * (law->a * s * s - law->b);
}

/* the slip elements' sum w_i z_i after a length change dy, z_i clamped to [-1, 1];
 * z_new receives the elements (may alias z) */
static double slip(const pamsim_muscle_law *law, const mjtNum *z, double dy, mjtNum *z_new)
{
    double wz = 0.0;
    int i;
    for (i = 0; i < law->n_slip; i++) {
        double zi = z[i] + dy * law->inv_delta[i];
        if (zi > 1.0) zi = 1.0;
        if (zi < -1.0) zi = -1.0;
        z_new[i] = zi;
        wz += law->w[i] * zi;
    }
    return wz;
}

static double muscle_length(const mjModel *m, const mjData *d, const pamsim_muscle_law *law,
                            int id)
{
    return law->yn_m + (d->actuator_length[id] - m->actuator_length0[id]);
}

static int muscle_nstate(const mjModel *m, int instance)
{
    pamsim_muscle_law law;
    double tf, te;
    int ids[PAMSIM_MAX_MUSCLES];
    int n = count_actuators(m, instance, ids);
    if (!pamsim_muscle_law_from_config(m, instance, &law, &tf, &te)) return 0;
    return n * muscle_state_size(&law);
}

static int muscle_init(const mjModel *m, mjData *d, int instance)
{
    muscle_instance *mi;
    int i, n;
    int ids[PAMSIM_MAX_MUSCLES];
    n = count_actuators(m, instance, ids);
    if (n < 1 || n > PAMSIM_MAX_MUSCLES) {
        mju_warning("pamsim.muscle: instance %d drives %d actuators, expected 1 to %d",
                    instance, n, PAMSIM_MAX_MUSCLES);
        return -1;
    }
    mi = (muscle_instance *)calloc(1, sizeof(*mi));
    if (mi == NULL) return -1;
    if (!pamsim_muscle_law_from_config(m, instance, &mi->law, &mi->tau_fill,
                                       &mi->tau_exhaust)) {
        free(mi);
        return -1;
    }
    for (i = 0; i < n; i++) {
        int id = ids[i];
        if (m->actuator_actnum[id] != 1 || m->actuator_dyntype[id] != mjDYN_NONE) {
            mju_warning("pamsim.muscle: actuator %d needs actdim=\"1\" and no dyntype (the "
                        "plugin owns its pressure), got actdim %d", id,
                        m->actuator_actnum[id]);
            free(mi);
            return -1;
        }
        if (m->plugin_statenum[instance] != n * muscle_state_size(&mi->law)) {
            mju_warning("pamsim.muscle: instance %d has %d state numbers, expected %d (a model "
                        "compiled with another version of the plugin?)", instance,
                        m->plugin_statenum[instance], n * muscle_state_size(&mi->law));
            free(mi);
            return -1;
        }
        mi->act[i] = id;
    }
    mi->nact = n;
    d->plugin_data[instance] = (uintptr_t)mi;
    return 0;
}

/* an instance's block of derived constants freed with its mjData (both plugins) */
static void free_block(mjData *d, int instance)
{
    free((void *)d->plugin_data[instance]);
    d->plugin_data[instance] = 0;
}

static void muscle_copy(mjData *dest, const mjModel *m, const mjData *src, int instance)
{
    (void)m;
    copy_block(dest, src, instance, sizeof(muscle_instance));
}

static void muscle_reset(const mjModel *m, mjtNum *plugin_state, void *plugin_data,
                         int instance)
{
    (void)plugin_data;
    mju_zero(plugin_state, m->plugin_statenum[instance]);
}

/* the delayed command of actuator id, clamped to its ctrlrange [Pa]; until the first
 * command has come through the delay (time < delay), the valve holds the pressure p it
 * has: the muscle was at rest there for all past time */
static double delayed_command(const mjModel *m, const mjData *d, int id, double p)
{
    mjtNum buf[1];
    const mjtNum *v;
    double u;
    if (m->actuator_history[2 * id] > 0 && d->time < m->actuator_delay[id]) return p;
    v = mj_readCtrl(m, d, id, d->time, buf, m->actuator_history[2 * id + 1]);
    u = v != NULL ? v[0] : buf[0];
    if (m->actuator_ctrllimited[id]) {
        if (u < m->actuator_ctrlrange[2 * id]) u = m->actuator_ctrlrange[2 * id];
        if (u > m->actuator_ctrlrange[2 * id + 1]) u = m->actuator_ctrlrange[2 * id + 1];
    }
    return u;
}

static void muscle_act_dot(const mjModel *m, mjData *d, int instance)
{
    const muscle_instance *mi = (const muscle_instance *)d->plugin_data[instance];
    double h = m->opt.timestep;
    int i;
    for (i = 0; i < mi->nact; i++) {
        int id = mi->act[i], adr = m->actuator_actadr[id];
        double p = d->act[adr], u = delayed_command(m, d, id, p);
        double tau = u >= p ? mi->tau_fill : mi->tau_exhaust;  /* fill or exhaust */
        /* exact first-order lag over the step for a held command, as an Euler rate */
        d->act_dot[adr] = (u - p) * -expm1(-h / tau) / h;
    }
}

/* the slip elements of muscle i of the instance at its length now: their sum w_i z_i;
 * z_new receives the elements, *y_out the length */
static double slip_now(const mjModel *m, const mjData *d, const muscle_instance *mi, int i,
                       const mjtNum *state, mjtNum *z_new, double *y_out)
{
    const pamsim_muscle_law *law = &mi->law;
    const mjtNum *s = state + i * muscle_state_size(law);
    double y = muscle_length(m, d, law, mi->act[i]);
    double dy = s[law->n_slip + 1] != 0.0 ? y - s[law->n_slip] : 0.0;
    *y_out = y;
    return slip(law, s, dy, z_new);
}

static void muscle_compute(const mjModel *m, mjData *d, int instance, int capability_bit)
{
    const muscle_instance *mi = (const muscle_instance *)d->plugin_data[instance];
    const pamsim_muscle_law *law = &mi->law;
    const mjtNum *state = d->plugin_state + m->plugin_stateadr[instance];
    mjtNum z[PAMSIM_MAX_ELEMENTS];
    double y, wz, p, t;
    int i, id;
    (void)capability_bit;
    for (i = 0; i < mi->nact; i++) {
        id = mi->act[i];
        wz = slip_now(m, d, mi, i, state, z, &y);
        p = d->act[m->actuator_actadr[id]];
        t = pamsim_tondu_tension(law, y, p) + law->slip_per_pa * p * wz
            + law->b_per_pa * p * d->actuator_velocity[id];
        d->actuator_force[id] = t > 0.0 ? -t : 0.0;  /* a slack muscle exerts nothing */
    }
}

/* the step's slip elements committed, at the lengths compute saw (actuator_length is not
 * recomputed by the integrator) */
static void muscle_advance(const mjModel *m, mjData *d, int instance)
{
    const muscle_instance *mi = (const muscle_instance *)d->plugin_data[instance];
    mjtNum *state = d->plugin_state + m->plugin_stateadr[instance];
    int i;
    for (i = 0; i < mi->nact; i++) {
        mjtNum *s = state + i * muscle_state_size(&mi->law);
        double y;
        slip_now(m, d, mi, i, state, s, &y);
        s[mi->law.n_slip] = y;
        s[mi->law.n_slip + 1] = 1.0;
    }
}

/* ------------------------------------------------------------------ joint -- */

typedef struct {
    int qadr, dadr;
    pamsim_joint_law law;
} joint_instance;

int pamsim_joint_law_from_config(const mjModel *m, int instance, pamsim_joint_law *law,
                                 int *joint_id)
{
    const char *name = mj_getPluginConfig(m, instance, "joint");
    double sat_deg;
    int ok = 1;
    memset(law, 0, sizeof(*law));
    *joint_id = name != NULL ? mj_name2id(m, mjOBJ_JOINT, name) : -1;
    if (*joint_id < 0) {
        mju_warning("pamsim.joint: config attribute 'joint' must name a joint of the model, "
                    "got '%s'", name != NULL ? name : "");
        return 0;
    }
    if (m->jnt_type[*joint_id] != mjJNT_HINGE && m->jnt_type[*joint_id] != mjJNT_SLIDE) {
        mju_warning("pamsim.joint: joint '%s' must be a hinge or a slide", name);
        return 0;
    }
    ok &= read_number(m, instance, "return_stiffness_nm_per_rad", &law->k_ret)
          && non_negative("return_stiffness_nm_per_rad", law->k_ret);
    ok &= read_number(m, instance, "return_linear_share", &law->linear_share)
          && non_negative("return_linear_share", law->linear_share);
    ok &= read_number(m, instance, "return_saturation_deg", &sat_deg)
          && positive("return_saturation_deg", sat_deg);
    ok &= read_number(m, instance, "tanh_friction_nm", &law->friction)
          && non_negative("tanh_friction_nm", law->friction);
    ok &= read_number(m, instance, "tanh_friction_rate_rad_s", &law->friction_rate)
          && positive("tanh_friction_rate_rad_s", law->friction_rate);
    if (ok && law->linear_share > 1.0) {
        mju_warning("pamsim.joint: return_linear_share must be in [0, 1], got %g",
                    law->linear_share);
        ok = 0;
    }
    law->theta_sat = sat_deg * DEG;
    return ok;
}

double pamsim_joint_torque(const pamsim_joint_law *law, double theta, double omega)
{
    double s = law->linear_share;
    double spring = law->k_ret * (s * theta
                                  + (1.0 - s) * law->theta_sat * tanh(theta / law->theta_sat));
    return -spring - law->friction * tanh(omega / law->friction_rate);
}

static int joint_nstate(const mjModel *m, int instance)
{
    (void)m;
    (void)instance;
    return 0;
}

static int joint_init(const mjModel *m, mjData *d, int instance)
{
    joint_instance *ji = (joint_instance *)calloc(1, sizeof(*ji));
    int id;
    if (ji == NULL) return -1;
    if (!pamsim_joint_law_from_config(m, instance, &ji->law, &id)) {
        free(ji);
        return -1;
    }
    ji->qadr = m->jnt_qposadr[id];
    ji->dadr = m->jnt_dofadr[id];
    d->plugin_data[instance] = (uintptr_t)ji;
    return 0;
}

static void joint_copy(mjData *dest, const mjModel *m, const mjData *src, int instance)
{
    (void)m;
    copy_block(dest, src, instance, sizeof(joint_instance));
}

static void joint_reset(const mjModel *m, mjtNum *plugin_state, void *plugin_data,
                        int instance)
{
    (void)m;
    (void)plugin_state;
    (void)plugin_data;
    (void)instance;
}

static void joint_compute(const mjModel *m, mjData *d, int instance, int capability_bit)
{
    const joint_instance *ji = (const joint_instance *)d->plugin_data[instance];
    (void)m;
    (void)capability_bit;
    d->qfrc_passive[ji->dadr] += pamsim_joint_torque(&ji->law, d->qpos[ji->qadr],
                                                     d->qvel[ji->dadr]);
}

/* ------------------------------------------------------------ registration -- */

static int registered(const char *name)
{
    int slot = -1;
    return mjp_getPlugin(name, &slot) != NULL;
}

/* whether the plugin registered under name has these attributes */
static int same_attributes(const char *name, const char *const *attrs, int n)
{
    int slot = -1, i;
    const mjpPlugin *p = mjp_getPlugin(name, &slot);
    if (p == NULL || p->nattribute != n) return 0;
    for (i = 0; i < n; i++) {
        if (strcmp(p->attributes[i], attrs[i]) != 0) return 0;
    }
    return 1;
}

int pamsim_plugins_compatible(void)
{
    return same_attributes(PAMSIM_MUSCLE_PLUGIN, MUSCLE_ATTRS, N_MUSCLE_ATTRS)
           && same_attributes(PAMSIM_JOINT_PLUGIN, JOINT_ATTRS, N_JOINT_ATTRS);
}

int pamsim_register_plugins(void)
{
    mjpPlugin p;
    if (mj_version() != mjVERSION_HEADER) {
        fprintf(stderr, "pamsim plugin: compiled against MuJoCo %d, loaded into %d: not "
                "registered\n", mjVERSION_HEADER, mj_version());
        return -1;
    }
    if (!registered(PAMSIM_MUSCLE_PLUGIN)) {
        mjp_defaultPlugin(&p);
        p.name = PAMSIM_MUSCLE_PLUGIN;
        p.capabilityflags |= mjPLUGIN_ACTUATOR;
        p.nattribute = N_MUSCLE_ATTRS;
        p.attributes = MUSCLE_ATTRS;
        p.nstate = muscle_nstate;
        p.init = muscle_init;
        p.destroy = free_block;
        p.copy = muscle_copy;
        p.reset = muscle_reset;
        p.compute = muscle_compute;
        p.advance = muscle_advance;
        p.actuator_act_dot = muscle_act_dot;
        mjp_registerPlugin(&p);
    }
    if (!registered(PAMSIM_JOINT_PLUGIN)) {
        mjp_defaultPlugin(&p);
        p.name = PAMSIM_JOINT_PLUGIN;
        p.capabilityflags |= mjPLUGIN_PASSIVE;
        p.nattribute = N_JOINT_ATTRS;
        p.attributes = JOINT_ATTRS;
        p.nstate = joint_nstate;
        p.init = joint_init;
        p.destroy = free_block;
        p.copy = joint_copy;
        p.reset = joint_reset;
        p.compute = joint_compute;
        mjp_registerPlugin(&p);
    }
    return pamsim_plugins_compatible() ? 0 : -1;
}

#ifndef PAMSIM_PLUGIN_NO_LIB_INIT
mjPLUGIN_LIB_INIT(pamsim_plugins) { pamsim_register_plugins(); }
#endif
