/*
 * pamsim's MuJoCo engine plugins (pam.c): the rig's muscles and joint terms.
 *
 * A host that compiles pam.c into itself (PAMRig.fmu) defines PAMSIM_PLUGIN_NO_LIB_INIT
 * and calls pamsim_register_plugins() before it loads a model; the plugin library
 * registers them when it is loaded. The law structs and functions below let a host or a
 * test evaluate the same terms at a chosen state.
 */
#ifndef PAMSIM_PAM_H
#define PAMSIM_PAM_H

#include <mujoco/mujoco.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Raised when the plugin's attributes or state layout change. */
#define PAMSIM_PLUGIN_ABI 1

#define PAMSIM_MUSCLE_PLUGIN "pamsim.muscle"
#define PAMSIM_JOINT_PLUGIN "pamsim.joint"

/* Most Maxwell-slip elements per muscle, most muscle actuators per instance. */
#define PAMSIM_MAX_ELEMENTS 8
#define PAMSIM_MAX_MUSCLES 8

#if defined(PAMSIM_PLUGIN_NO_LIB_INIT)
#define PAMSIM_PLUGIN_API  /* compiled into a host: nothing of the plugin is exported */
#elif defined(_WIN32)
#define PAMSIM_PLUGIN_API __declspec(dllexport)
#elif defined(__GNUC__)
#define PAMSIM_PLUGIN_API __attribute__((visibility("default")))
#else
#define PAMSIM_PLUGIN_API
#endif

/* One muscle's force law, SI units. */
typedef struct {
    double area_m2, a, b, k, k_rise, k_pressure_pa, y0_m, yn_m;
    double slip_per_pa;          /* h A0 [N/Pa], hysteresis_scale included */
    double b_per_pa;             /* damping per pascal [N s/m/Pa] */
    int n_slip;
    double w[PAMSIM_MAX_ELEMENTS], inv_delta[PAMSIM_MAX_ELEMENTS];
} pamsim_muscle_law;

/* The joint's return spring and regularised friction, SI units. */
typedef struct {
    double k_ret, linear_share, theta_sat, friction, friction_rate;
} pamsim_joint_law;

/* Register pamsim.muscle and pamsim.joint unless already registered; -1 when this
 * file was compiled against another MuJoCo version than the one running, or when the
 * plugins registered under these names (another copy, loaded first) have other
 * attributes than this file's. */
PAMSIM_PLUGIN_API int pamsim_register_plugins(void);

/* 1 if the registered pamsim plugins have this file's attributes. */
int pamsim_plugins_compatible(void);

/* The force law's coefficients from the PlantParams fields (Tondu and Lopez 2000:
 * A0 = pi d^2 / 4, a = 3 / tan^2 alpha0, b = 1 / sin^2 alpha0); slip and damping
 * are left as they are. */
void pamsim_muscle_law_init(pamsim_muscle_law *law, double diameter_m, double braid_angle_deg,
                            double k, double k_rise, double k_pressure_mpa, double y0_m,
                            double yn_m);

/* The laws of plugin instance `instance` from its config attributes; 0 (with a MuJoCo
 * warning naming the attribute) when one is missing or out of range. */
int pamsim_muscle_law_from_config(const mjModel *m, int instance, pamsim_muscle_law *law,
                                  double *tau_fill, double *tau_exhaust);
int pamsim_joint_law_from_config(const mjModel *m, int instance, pamsim_joint_law *law,
                                 int *joint_id);

/* Tondu-Lopez tension A0 P c(y, P) [N] (negative beyond the free contraction). */
double pamsim_tondu_tension(const pamsim_muscle_law *law, double y_m, double p_pa);

/* The joint plugin's generalised force at (theta, omega) [N m]. */
double pamsim_joint_torque(const pamsim_joint_law *law, double theta, double omega);

#ifdef __cplusplus
}
#endif

#endif /* PAMSIM_PAM_H */
