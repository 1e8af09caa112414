/*
 * The reference model of Reference.fmu: the paper's trajectories (pamsim.trajectories)
 * as the pamfmu_model_* hooks of instance.h. config.h (generated from
 * fmu/ref_variables.py) holds the scenario table and the Fourier coefficients of the knee
 * gait, fitted from pamsim/data/kneeflex_schwartz2008.csv at build time.
 *
 * A trajectory is c0 + sum_h a_h cos(h w t) + b_h sin(h w t), w = 2 pi / period, evaluated
 * in the operand order of Trajectory.__call__ so that it rounds like Python. Sample k is at
 * t_k = start + k ts; after it the outputs are r(t_(k+1)) and r(t_(k+1) + preview ts): the
 * outputs at any time are those of the last sample instant.
 */
#define PAMFMU_MODEL_IMPLEMENTATION
#include "instance.h"

#include <math.h>
#include <string.h>

typedef struct {
    double coeffs[PAMREF_N_COEFFS];
    int n_coeffs;
    double period;  /* [s] */
    long preview;
} ref_run;

#define RUN(inst) ((ref_run *)(inst)->model)

/* The period from t_k ends in the reference at t_(k+1), shown from t_(k+1) on. */
unsigned pamfmu_model_output_delay(void) { return 1; }

/* The trajectory of the parameters: 0, or 1 and a message naming the bad value. */
static int trajectory(const pamfmu *inst, ref_run *run)
{
    long long id = inst->ints[VR_scenario];
    double amplitude = inst->real[VR_amplitude], freq = inst->real[VR_frequency];
    double cycle = inst->real[VR_gait_period], scale;
    int i;
    if (id < 0 || id >= PAMREF_N_SCENARIOS) return 1;
    if (amplitude < 0.0) amplitude = PAMREF_AMPLITUDE[id];
    memset(run->coeffs, 0, sizeof(run->coeffs));
    if (PAMREF_IS_GAIT[id]) {
        run->period = cycle < 0.0 ? PAMREF_X[id] : cycle;
        scale = amplitude / PAMREF_KNEE_PEAK;  /* gait(): knee_fourier() * (peak / max) */
        for (i = 0; i < PAMREF_N_COEFFS; i++) run->coeffs[i] = PAMREF_KNEE[i] * scale;
        run->n_coeffs = PAMREF_N_COEFFS;
    } else {
        run->period = 1.0 / (freq < 0.0 ? PAMREF_X[id] : freq);  /* sine(): 1 / f */
        run->coeffs[2] = amplitude;  /* sine(): [0, 0, amplitude] */
        run->n_coeffs = 3;
    }
    run->preview = (long)inst->ints[VR_preview];
    return 0;
}

static double evaluate(const ref_run *run, double t)
{
    double w = 2.0 * PAMREF_PI / run->period, out = run->coeffs[0];
    int h;
    for (h = 1; h <= (run->n_coeffs - 1) / 2; h++) {
        double a = run->coeffs[2 * h - 1], b = run->coeffs[2 * h];
        out += a * cos((double)h * w * t) + b * sin((double)h * w * t);
    }
    return out;
}

/* r and r_ahead after n samples (at t_n) */
static void store(pamfmu *inst, const ref_run *run, unsigned long long n)
{
    double t0 = inst->start_time, ts = inst->real[VR_ts];
    inst->real[VR_r] = evaluate(run, t0 + (double)n * ts);
    inst->real[VR_r_ahead] = evaluate(run, t0 + (double)(n + (unsigned long long)run->preview)
                                               * ts);
}

void pamfmu_model_idle_outputs(pamfmu *inst)
{
    ref_run run;
    if (trajectory(inst, &run) == 0 && run.period > 0.0 && isfinite(run.period)) {
        store(inst, &run, 0);
    } else {
        inst->real[VR_r] = inst->real[VR_r_ahead] = 0.0;
    }
}

static int check(pamfmu *inst)
{
    const double *r = inst->real;
    if (!(r[VR_ts] > 0.0) || !isfinite(r[VR_ts])) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: ts must be > 0 s, got %.17g", r[VR_ts]);
        return 0;
    }
    if (r[VR_frequency] == 0.0 || (r[VR_frequency] > 0.0 && !isfinite(r[VR_frequency]))) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: frequency must be > 0 Hz (negative: the "
                         "scenario's), got %.17g", r[VR_frequency]);
        return 0;
    }
    if (r[VR_gait_period] == 0.0 || (r[VR_gait_period] > 0.0 && !isfinite(r[VR_gait_period]))) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: gait_period must be > 0 s (negative: the "
                         "scenario's), got %.17g", r[VR_gait_period]);
        return 0;
    }
    return 1;
}

pamfmu_status pamfmu_model_start(pamfmu *inst)
{
    ref_run *run;
    if (!check(inst)) return PAMFMU_ERROR;
    run = (ref_run *)inst->alloc(1, sizeof(ref_run));
    if (run == NULL) {
        PAMFMU_LOG_ERROR(inst, "out of memory for the reference");
        return PAMFMU_ERROR;
    }
    if (trajectory(inst, run) != 0) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: scenario must be 0 to %d, got %lld",
                         PAMREF_N_SCENARIOS - 1, inst->ints[VR_scenario]);
        inst->release(run);
        return PAMFMU_ERROR;
    }
    inst->model = run;
    store(inst, run, 0);
    pamfmu_log(inst, PAMFMU_OK, "logEvents", "initialised: scenario %s, period %g s, "
               "preview %ld samples", PAMREF_NAMES[inst->ints[VR_scenario]], run->period,
               run->preview);
    return PAMFMU_OK;
}

pamfmu_status pamfmu_model_step(pamfmu *inst, double t)
{
    (void)t;
    store(inst, RUN(inst), inst->n_steps + 1);
    return PAMFMU_OK;
}

void pamfmu_model_stop(pamfmu *inst)
{
    if (inst->model != NULL) {
        inst->release(inst->model);
        inst->model = NULL;
    }
}

int pamfmu_model_calculated(const pamfmu *inst, unsigned vr, long long *value)
{
    (void)inst;
    (void)vr;
    (void)value;
    return 0;  /* no calculated parameters */
}
