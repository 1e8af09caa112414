/*
 * The FMI-version-independent part of every pamsim FMU: variable storage, the life
 * cycle state machine, argument checks and doStep. fmi2.c and fmi3.c translate the
 * FMI calls into these functions and are shared by every model; config.h (generated
 * from the model's variable table) supplies the value references and the variable
 * table, in which every model has the fixed parameter ts (the sample time, VR_ts); the
 * model's own logic sits behind the pamfmu_model_* hooks declared at the end,
 * implemented once per model (model_ctl.c: DFISMC.fmu and DSMC.fmu; model_rig.c:
 * PAMRig.fmu; model_ref.c: Reference.fmu).
 */
#ifndef PAMFMU_INSTANCE_H
#define PAMFMU_INSTANCE_H

#include <stddef.h>

#include "config.h"

/* Status codes, numbered as fmi2Status and fmi3Status. */
typedef enum {
    PAMFMU_OK = 0,
    PAMFMU_WARNING = 1,
    PAMFMU_DISCARD = 2,
    PAMFMU_ERROR = 3,
    PAMFMU_FATAL = 4
} pamfmu_status;

typedef enum {
    PAMFMU_INSTANTIATED,
    PAMFMU_INIT,
    PAMFMU_STEP,
    PAMFMU_TERMINATED
} pamfmu_state;

typedef void *(*pamfmu_calloc_fn)(size_t nobj, size_t size);
typedef void (*pamfmu_free_fn)(void *obj);

struct pamfmu;
/* Hands one finished message to the importer's logger. */
typedef void (*pamfmu_emit_fn)(struct pamfmu *inst, pamfmu_status status,
                               const char *category, const char *message);

typedef struct pamfmu {
    char *name;
    char *resources;            /* the FMU's resources/ folder, ending in '/', or NULL */
    pamfmu_state state;
    int logging_on;
    pamfmu_emit_fn emit;
    void *env;                  /* the wrapper's callbacks / environment */
    pamfmu_calloc_fn alloc;
    pamfmu_free_fn release;
    double real[PAMFMU_N_VR];   /* Real / Float64 variables by value reference */
    long long ints[PAMFMU_N_VR];  /* Integer / Int32 / enumeration / Boolean variables */
    void *model;                /* the model's run, from ExitInitializationMode to Reset */
    double start_time;
    double end_time;            /* where the last communication step ended (the master's) */
    unsigned long long n_steps;   /* samples computed: start + n ts is the next instant */
    unsigned long long n_latched; /* samples whose inputs are latched (n_steps or + 1) */
    double held[PAMFMU_N_VR];   /* the inputs as latched at the last sample instant */
} pamfmu;

/* resources: the resources/ folder as a native path or a file: URI (FMI 2), or NULL. */
pamfmu *pamfmu_new(const char *name, const char *resources, pamfmu_calloc_fn alloc,
                   pamfmu_free_fn release, pamfmu_emit_fn emit, void *env, int logging_on);
void pamfmu_delete(pamfmu *inst);

void pamfmu_log(pamfmu *inst, pamfmu_status status, const char *category,
                const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define PAMFMU_LOG_ERROR(inst, ...) pamfmu_log((inst), PAMFMU_ERROR, "logStatusError", __VA_ARGS__)

/* Checks that inst is not NULL and is in one of the states of mask (1 << state). */
int pamfmu_allowed(pamfmu *inst, const char *function, unsigned mask);
#define PAMFMU_MASK(s) (1u << (unsigned)(s))
#define PAMFMU_ANY (PAMFMU_MASK(PAMFMU_INSTANTIATED) | PAMFMU_MASK(PAMFMU_INIT) | \
                    PAMFMU_MASK(PAMFMU_STEP) | PAMFMU_MASK(PAMFMU_TERMINATED))

pamfmu_status pamfmu_enter_init(pamfmu *inst, double start_time);
pamfmu_status pamfmu_exit_init(pamfmu *inst);
pamfmu_status pamfmu_terminate(pamfmu *inst);
pamfmu_status pamfmu_reset(pamfmu *inst);
/* A communication step [t, t + h] of any size h >= 0: the model is a sampled-data
 * system and runs once for each sample instant start + n ts the step reaches (within
 * PAMFMU_GRID_REL_TOL ts), on the inputs as they are at the step's start, held; its
 * outputs hold between the instants. */
pamfmu_status pamfmu_do_step(pamfmu *inst, double t, double h);
/* The FMU's time: the end of the last communication step, or start + n ts (n from the
 * sample counter) when it ends within PAMFMU_GRID_REL_TOL ts of that instant. */
double pamfmu_time(const pamfmu *inst);
/* A communication point or step end this close to a sample instant (a fraction of ts)
 * is that instant: the rounding of a master's summed time grid. */
#define PAMFMU_GRID_REL_TOL 1e-6

/* Kinds of integer-valued variables, for the type checks of the getters. */
#define PAMFMU_INT_PLAIN 1u  /* FMI 2 Integer, FMI 3 Int32 */
#define PAMFMU_INT_ENUM 2u   /* FMI 2 Integer, FMI 3 Int64 (enumerations) */
#define PAMFMU_INT_BOOL 4u   /* FMI 2 and FMI 3 Boolean */

pamfmu_status pamfmu_get_real(pamfmu *inst, unsigned vr, double *value);
pamfmu_status pamfmu_set_real(pamfmu *inst, unsigned vr, double value);
pamfmu_status pamfmu_get_int(pamfmu *inst, unsigned vr, unsigned kinds, long long *value);
pamfmu_status pamfmu_set_int(pamfmu *inst, unsigned vr, unsigned kinds, long long value);

/* ------------------------------------------------------------------------------------
 * The model behind the FMU: implemented once per model. The hooks reach the variables
 * through inst->real / inst->ints by value reference and report their own errors with
 * PAMFMU_LOG_ERROR, giving the expected and the actual value.
 */

/* When a sample's result shows in the outputs, in samples after its instant: 0 (a
 * controller: computed at the instant from the inputs there, seen right after it) or 1
 * (the rig: the state one period later, seen from the next instant on). */
unsigned pamfmu_model_output_delay(void);
/* Set the outputs while there is no run (before ExitInitializationMode, after Reset). */
void pamfmu_model_idle_outputs(pamfmu *inst);
/* ExitInitializationMode: check the parameters, create the run in inst->model and set
 * the outputs at the start time. On an error nothing stays allocated. */
pamfmu_status pamfmu_model_start(pamfmu *inst);
/* One sample period from its instant t, on the latched inputs inst->held (the caller
 * decides which instants a communication step reaches). On an error the outputs keep
 * their values. */
pamfmu_status pamfmu_model_step(pamfmu *inst, double t);
/* Free the run (nothing happens without one). */
void pamfmu_model_stop(pamfmu *inst);
/* A calculated integer parameter: returns 1 and sets *value if vr is one, else 0. */
int pamfmu_model_calculated(const pamfmu *inst, unsigned vr, long long *value);

#endif /* PAMFMU_INSTANCE_H */
