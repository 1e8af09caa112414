/*
 * FMI-version-independent instance handling (see instance.h), shared by every model.
 *
 * The model is a sampled-data system: its sample instants are start + n ts with n from
 * an integer counter, never accumulated. A communication step of any size runs the
 * model once for each instant it reaches and holds the outputs in between.
 * Every entry point checks the instance state and its arguments first; error
 * messages give the expected and the actual value.
 */
#define PAMFMU_IMPLEMENTATION
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const STATE_NAMES[] = {"instantiated", "initialization mode", "step mode",
                                          "terminated"};

void pamfmu_log(pamfmu *inst, pamfmu_status status, const char *category, const char *fmt, ...)
{
    char message[512];
    va_list ap;
    if (inst == NULL || inst->emit == NULL) {
        return;
    }
    if (status == PAMFMU_OK && !inst->logging_on) {
        return;  /* errors and warnings are always reported */
    }
    va_start(ap, fmt);
    vsnprintf(message, sizeof(message), fmt, ap);
    va_end(ap);
    inst->emit(inst, status, category, message);
}

#define LOG_ERROR PAMFMU_LOG_ERROR

int pamfmu_allowed(pamfmu *inst, const char *function, unsigned mask)
{
    if (inst == NULL) {
        return 0;
    }
    if (!(mask & PAMFMU_MASK(inst->state))) {
        LOG_ERROR(inst, "%s must not be called in state \"%s\"", function,
                  STATE_NAMES[inst->state]);
        return 0;
    }
    return 1;
}

static void load_start_values(pamfmu *inst)
{
    unsigned vr;
    for (vr = 0; vr < PAMFMU_N_VR; vr++) {
        inst->real[vr] = PAMFMU_VARS[vr].start;
        inst->ints[vr] = (long long)PAMFMU_VARS[vr].start;
    }
}

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* The resources/ folder as a native path ending in '/': a file: URI (FMI 2's
 * fmuResourceLocation, "file:///dir", "file://localhost/dir", "file:/dir", percent
 * escapes decoded) or a path (FMI 3's resourcePath). NULL for NULL or "". */
static char *resource_dir(pamfmu_calloc_fn alloc, const char *location)
{
    const char *p = location;
    char *out;
    size_t n, j = 0;
    if (p == NULL || *p == '\0') return NULL;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//localhost/", 12) == 0) {
            p += 11;
        } else if (strncmp(p, "///", 3) == 0) {
            p += 2;
        }
    }
    n = strlen(p);
    out = (char *)alloc(n + 2, 1);
    if (out == NULL) return NULL;
    for (; *p != '\0'; p++) {
        int hi, lo;
        if (*p == '%' && (hi = hex_digit(p[1])) >= 0 && (lo = hex_digit(p[2])) >= 0) {
            out[j++] = (char)(16 * hi + lo);
            p += 2;
        } else {
            out[j++] = *p;
        }
    }
    if (j == 0 || out[j - 1] != '/') out[j++] = '/';
    out[j] = '\0';
#if defined(_WIN32)
    /* file:///C:/dir gives /C:/dir: the drive letter starts a Windows path */
    if (j > 3 && out[0] == '/' && out[2] == ':'
        && ((out[1] >= 'A' && out[1] <= 'Z') || (out[1] >= 'a' && out[1] <= 'z'))) {
        memmove(out, out + 1, j);
    }
#endif
    return out;
}

pamfmu *pamfmu_new(const char *name, const char *resources, pamfmu_calloc_fn alloc,
                   pamfmu_free_fn release, pamfmu_emit_fn emit, void *env, int logging_on)
{
    pamfmu *inst;
    size_t len;
    if (alloc == NULL || release == NULL) {
        return NULL;
    }
    inst = (pamfmu *)alloc(1, sizeof(pamfmu));
    if (inst == NULL) {
        return NULL;
    }
    len = strlen(name != NULL ? name : "") + 1;
    inst->name = (char *)alloc(len, 1);
    if (inst->name == NULL) {
        release(inst);
        return NULL;
    }
    memcpy(inst->name, name != NULL ? name : "", len);
    inst->resources = resource_dir(alloc, resources);
    inst->alloc = alloc;
    inst->release = release;
    inst->emit = emit;
    inst->env = env;
    inst->logging_on = logging_on;
    inst->state = PAMFMU_INSTANTIATED;
    inst->model = NULL;
    load_start_values(inst);
    pamfmu_model_idle_outputs(inst);
    return inst;
}

void pamfmu_delete(pamfmu *inst)
{
    pamfmu_free_fn release;
    if (inst == NULL) {
        return;
    }
    release = inst->release;
    pamfmu_model_stop(inst);
    if (inst->resources != NULL) release(inst->resources);
    release(inst->name);
    release(inst);
}

/* The sample time ts [s]: the model's parameter ts, which is fixed from
 * ExitInitializationMode on (every model's variable table has it). */
static double step_size(const pamfmu *inst)
{
    return inst->real[VR_ts];
}

static double sample_time(const pamfmu *inst, unsigned long long n)
{
    return inst->start_time + (double)n * step_size(inst);
}

double pamfmu_time(const pamfmu *inst)
{
    double ts = step_size(inst);
    double n, grid;
    if (!(ts > 0.0) || !isfinite(ts)) return inst->end_time;
    n = floor((inst->end_time - inst->start_time) / ts + 0.5);
    grid = inst->start_time + n * ts;
    return fabs(grid - inst->end_time) <= PAMFMU_GRID_REL_TOL * ts ? grid : inst->end_time;
}

pamfmu_status pamfmu_enter_init(pamfmu *inst, double start_time)
{
    if (!pamfmu_allowed(inst, "EnterInitializationMode", PAMFMU_MASK(PAMFMU_INSTANTIATED))) {
        return PAMFMU_ERROR;
    }
    if (!isfinite(start_time)) {
        LOG_ERROR(inst, "startTime must be finite, got %g", start_time);
        return PAMFMU_ERROR;
    }
    inst->start_time = start_time;
    inst->end_time = start_time;
    inst->n_steps = inst->n_latched = 0;
    inst->state = PAMFMU_INIT;
    return PAMFMU_OK;
}

pamfmu_status pamfmu_exit_init(pamfmu *inst)
{
    pamfmu_status status;
    if (!pamfmu_allowed(inst, "ExitInitializationMode", PAMFMU_MASK(PAMFMU_INIT))) {
        return PAMFMU_ERROR;
    }
    status = pamfmu_model_start(inst);
    if (status > PAMFMU_WARNING) {
        /* stays in initialization mode: the parameters can be corrected */
        pamfmu_model_stop(inst);
        return status;
    }
    inst->state = PAMFMU_STEP;
    return status;
}

pamfmu_status pamfmu_terminate(pamfmu *inst)
{
    if (!pamfmu_allowed(inst, "Terminate", PAMFMU_MASK(PAMFMU_STEP))) {
        return PAMFMU_ERROR;
    }
    inst->state = PAMFMU_TERMINATED;
    return PAMFMU_OK;
}

pamfmu_status pamfmu_reset(pamfmu *inst)
{
    if (!pamfmu_allowed(inst, "Reset", PAMFMU_ANY)) {
        return PAMFMU_ERROR;
    }
    pamfmu_model_stop(inst);  /* the parameters may change before the next init */
    load_start_values(inst);
    inst->n_steps = inst->n_latched = 0;
    inst->start_time = inst->end_time = 0.0;
    pamfmu_model_idle_outputs(inst);
    inst->state = PAMFMU_INSTANTIATED;
    return PAMFMU_OK;
}

static void latch_inputs(pamfmu *inst)
{
    unsigned vr;
    for (vr = 0; vr < PAMFMU_N_VR; vr++) {
        if (PAMFMU_VARS[vr].causality == PAMFMU_C_INPUT) inst->held[vr] = inst->real[vr];
    }
    inst->n_latched = inst->n_steps + 1;
}

/* Run every sample the step [.., t_end] reaches: an instant is latched (its inputs
 * taken) when it lies before t_end, and computed when its result is due by t_end. */
static pamfmu_status run_samples(pamfmu *inst, double t_end, int *progressed)
{
    double tol = PAMFMU_GRID_REL_TOL * step_size(inst);
    unsigned delay = pamfmu_model_output_delay();
    pamfmu_status status, worst = PAMFMU_OK;
    for (;;) {
        if (inst->n_latched == inst->n_steps && sample_time(inst, inst->n_steps) < t_end - tol) {
            latch_inputs(inst);
        }
        if (inst->n_latched == inst->n_steps
            || (delay > 0 && !(sample_time(inst, inst->n_steps + delay) <= t_end + tol))) {
            return worst;
        }
        status = pamfmu_model_step(inst, sample_time(inst, inst->n_steps));
        if (status > PAMFMU_WARNING) {
            inst->n_latched = inst->n_steps;  /* a retry latches the inputs again */
            return status;
        }
        if (status > worst) worst = status;
        inst->n_steps++;
        *progressed = 1;
    }
}

pamfmu_status pamfmu_do_step(pamfmu *inst, double t, double h)
{
    double tol;
    int progressed = 0;
    pamfmu_status status;
    if (!pamfmu_allowed(inst, "DoStep", PAMFMU_MASK(PAMFMU_STEP))) {
        return PAMFMU_ERROR;
    }
    tol = PAMFMU_GRID_REL_TOL * step_size(inst);
    if (!(h >= 0.0) || !isfinite(h)) {
        LOG_ERROR(inst, "communicationStepSize must be >= 0 s and finite, got %.17g s", h);
        return PAMFMU_ERROR;
    }
    if (!(fabs(t - inst->end_time) <= tol)) {
        LOG_ERROR(inst, "currentCommunicationPoint must be where the previous step ended, "
                  "%.17g s (within %.3g s), got %.17g s", pamfmu_time(inst), tol, t);
        return PAMFMU_ERROR;
    }
    status = run_samples(inst, t + h, &progressed);
    if (status > PAMFMU_WARNING) {
        /* the samples before the failing one stand: the FMU is at its instant */
        if (progressed) inst->end_time = sample_time(inst, inst->n_steps);
        return status;
    }
    inst->end_time = t + h;
    return status;
}

/* ---------------------------------------------------------------- values -- */

static const pamfmu_var_info *lookup(pamfmu *inst, unsigned vr)
{
    if (vr >= PAMFMU_N_VR || PAMFMU_VARS[vr].name == NULL) {
        LOG_ERROR(inst, "unknown value reference %u", vr);
        return NULL;
    }
    return &PAMFMU_VARS[vr];
}

static int settable(pamfmu *inst, const pamfmu_var_info *v)
{
    if (v->causality == PAMFMU_C_PARAMETER) {
        if (inst->state != PAMFMU_INSTANTIATED && inst->state != PAMFMU_INIT) {
            LOG_ERROR(inst, "parameter %s is fixed: it can be set only before "
                      "ExitInitializationMode (state is \"%s\")", v->name,
                      STATE_NAMES[inst->state]);
            return 0;
        }
        return 1;
    }
    if (v->causality == PAMFMU_C_INPUT) {
        if (inst->state == PAMFMU_TERMINATED) {
            LOG_ERROR(inst, "input %s cannot be set after Terminate", v->name);
            return 0;
        }
        return 1;
    }
    LOG_ERROR(inst, "variable %s cannot be set (it is not a parameter or an input)", v->name);
    return 0;
}

pamfmu_status pamfmu_get_real(pamfmu *inst, unsigned vr, double *value)
{
    const pamfmu_var_info *v = lookup(inst, vr);
    if (v == NULL) return PAMFMU_ERROR;
    if (v->type != PAMFMU_T_REAL) {
        LOG_ERROR(inst, "variable %s (vr %u) is not a Real/Float64 variable", v->name, vr);
        return PAMFMU_ERROR;
    }
    if (vr == VR_time) {
        *value = pamfmu_time(inst);
        return PAMFMU_OK;
    }
    if (v->causality == PAMFMU_C_OUTPUT && inst->model == NULL) {
        pamfmu_model_idle_outputs(inst);  /* before the run: they follow the parameters */
    }
    *value = inst->real[vr];
    return PAMFMU_OK;
}

pamfmu_status pamfmu_set_real(pamfmu *inst, unsigned vr, double value)
{
    const pamfmu_var_info *v = lookup(inst, vr);
    if (v == NULL) return PAMFMU_ERROR;
    if (v->type != PAMFMU_T_REAL) {
        LOG_ERROR(inst, "variable %s (vr %u) is not a Real/Float64 variable", v->name, vr);
        return PAMFMU_ERROR;
    }
    if (!settable(inst, v)) return PAMFMU_ERROR;
    if (!isfinite(value) && !(v->allow_inf && value > 0.0)) {
        /* the value is not stored: the model keeps its state and last inputs */
        LOG_ERROR(inst, "%s must be finite%s, got %g", v->name, v->allow_inf ? " or +inf" : "",
                  value);
        return PAMFMU_ERROR;
    }
    inst->real[vr] = value;
    return PAMFMU_OK;
}

static int int_kind_ok(pamfmu *inst, const pamfmu_var_info *v, unsigned vr, unsigned kinds)
{
    unsigned kind = v->type == PAMFMU_T_INT ? PAMFMU_INT_PLAIN
                    : v->type == PAMFMU_T_ENUM ? PAMFMU_INT_ENUM
                    : v->type == PAMFMU_T_BOOL ? PAMFMU_INT_BOOL : 0u;
    if (!(kind & kinds)) {
        LOG_ERROR(inst, "variable %s (vr %u) has another type than the one accessed", v->name,
                  vr);
        return 0;
    }
    return 1;
}

pamfmu_status pamfmu_get_int(pamfmu *inst, unsigned vr, unsigned kinds, long long *value)
{
    const pamfmu_var_info *v = lookup(inst, vr);
    if (v == NULL || !int_kind_ok(inst, v, vr, kinds)) return PAMFMU_ERROR;
    if (!pamfmu_model_calculated(inst, vr, value)) {
        *value = inst->ints[vr];
    }
    return PAMFMU_OK;
}

pamfmu_status pamfmu_set_int(pamfmu *inst, unsigned vr, unsigned kinds, long long value)
{
    const pamfmu_var_info *v = lookup(inst, vr);
    if (v == NULL || !int_kind_ok(inst, v, vr, kinds) || !settable(inst, v)) return PAMFMU_ERROR;
    if (value < v->min || value > v->max) {
        LOG_ERROR(inst, "%s must be in [%.0f, %.0f], got %.0f", v->name, v->min, v->max,
                  (double)value);
        return PAMFMU_ERROR;
    }
    inst->ints[vr] = value;
    return PAMFMU_OK;
}
