/*
 * pamctl: the DFISMC and DSMC control laws of pamsim in portable C99.
 *
 * No FMI and no platform dependency: the FMI 2 and FMI 3 wrappers (fmi2.c,
 * fmi3.c) and the test/benchmark programs all use this interface. The code
 * mirrors the Python reference in controllers/ (_law.py, smc.py, observer.py, periodic.py,
 * foi.py) operation by operation, so both produce the same control sequence to
 * rounding.
 *
 * Units as in the Python API: angles [deg], pressures [MPa], time [s].
 */
#ifndef PAMCTL_H
#define PAMCTL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Sliding surface (which law); PAMCTL_LAW_PISMITH is the PI-Smith baseline of
 * fmu/pismith.h, which the native loop runs beside these (no FMU, no pamctl_step). */
enum { PAMCTL_LAW_DFISMC = 0, PAMCTL_LAW_DSMC = 1, PAMCTL_LAW_PISMITH = 2 };
/* Variant of the law (controllers.smc.VARIANTS, in that order). */
enum { PAMCTL_VARIANT_DELAY = 0, PAMCTL_VARIANT_PAPER = 1, PAMCTL_VARIANT_REPETITIVE = 2 };
/* Disturbance predictor of the delay and repetitive variants ("gain", "hold"). */
enum { PAMCTL_PREDICTOR_GAIN = 0, PAMCTL_PREDICTOR_HOLD = 1 };

/* The disturbance memory of the repetitive variant (controllers.periodic): at most
 * MAX_CELLS cells (a fixed array: no allocation), periods up to MAX_PERIOD_SAMPLES,
 * each cell smoothed with its neighbours by Q_SIDE, 1 - 2 Q_SIDE, Q_SIDE when it is
 * rewritten. tests/test_periodic.py checks these against the Python constants. */
#define PAMCTL_MAX_CELLS 256
/* Longest short memory of the fractional integral [samples]: controllers.foi.MAX_MEMORY_SAMPLES */
#define PAMCTL_MAX_MEMORY_SAMPLES 1000000L
#define PAMCTL_MAX_PERIOD_SAMPLES 20000.0
#define PAMCTL_Q_SIDE 0.25

/* Return codes. */
enum {
    PAMCTL_OK = 0,
    PAMCTL_EPARAM = 1,  /* a parameter has a value it cannot take */
    PAMCTL_EINPUT = 2,  /* an input is not finite */
    PAMCTL_ENOMEM = 3,  /* allocation failed */
    PAMCTL_ENUM = 4,    /* the control came out non-finite */
    PAMCTL_ESTATE = 5   /* not initialised */
};

typedef struct {
    int law;            /* PAMCTL_LAW_* */
    /* SOPDT design model, eq. 4 */
    double a1, a2;      /* denominator [-] */
    double b1, b2;      /* numerator [deg/MPa] */
    long d;             /* dead time [samples] */
    double ts;          /* sample time [s] */
    /* DFISMC surface */
    double alpha;       /* fractional order, (0, 1] */
    double k_i;         /* integral gain K_I >= 0 */
    double memory_s;    /* short memory L [s] */
    /* DSMC surface */
    double lam;         /* lambda > -1 */
    double k_sw;        /* switching gain K_sw >= 0 [deg] */
    /* shared */
    double u_min, u_max;   /* differential pressure limits [MPa] */
    double p0_mpa;         /* nominal pressure P0 of eq. 3 [MPa] */
    double p_max_mpa;      /* regulator ceiling of eq. 3 [MPa] */
    int variant;           /* PAMCTL_VARIANT_* */
    double reach;          /* rho in [0, 1); negative: the variant's default */
    double beta;           /* pole of the offset low-pass(es), [0, 1); negative: default */
    int predictor;         /* PAMCTL_PREDICTOR_* */
    /* repetitive variant: the disturbance memory */
    double period_s;       /* period of the reference [s]; 0: no memory */
    double learn;          /* learning gain per cycle, [0, 1] */
    /* 0: no disturbance estimate (delay, paper): the Smith prediction / eq. 19 without
     * p_hat (controllers.smc disturbance_observer) */
    int disturbance_observer;
    /* DelayObserver options without a controller keyword */
    double forgetting;     /* RLS forgetting factor, (0, 1] */
    double theta_lo, theta_hi;  /* bounds on theta */
    double p_max_rls;      /* bound on the RLS covariance */
    double default_reach;  /* reach used for the delay variant when reach < 0 */
    /* defaults and constants of the variants without a controller keyword */
    double default_reach_repetitive;  /* reach of the repetitive variant when reach < 0 */
    double default_beta;              /* beta of the delay variant when beta < 0 */
    double default_beta_repetitive;   /* beta of the repetitive variant when beta < 0 */
    double leak;           /* share of a memory cell forgotten at each rewrite, [0, 1] */
    long cell_samples;     /* target width of a memory cell [samples], >= 1 */
} pamctl_params;

/* Outputs of one step (controllers.StepInfo plus eq. 3). */
typedef struct {
    double u;        /* applied differential pressure u_k [MPa] */
    double u_raw;    /* before the limits [MPa] */
    double p_a;      /* anterior pressure, eq. 3 clipped [MPa] */
    double p_p;      /* posterior pressure, eq. 3 clipped [MPa] */
    double e;        /* error the surface is built on [deg] */
    double s;        /* sliding surface [deg] */
    double p_hat;    /* disturbance estimate [deg] */
    double y_pred;   /* regulated output [deg] */
} pamctl_out;

typedef void *(*pamctl_calloc_fn)(size_t nobj, size_t size);
typedef void (*pamctl_free_fn)(void *obj);

typedef struct {
    pamctl_params p;
    double reach;           /* resolved rho */
    double beta;            /* resolved pole of the offset low-pass(es) */
    long preview;           /* samples of reference preview: horizon + 1 */
    /* memory */
    pamctl_calloc_fn alloc;
    pamctl_free_fn release;
    /* fractional integral (controllers.foi.FractionalIntegral) */
    long n;                 /* memory samples N */
    double *w;              /* weights, newest first, N */
    double *w_old;          /* weights, oldest first, N */
    double *buf;            /* doubled ring of differences, 2N */
    long pos;
    double foi_last;
    double foi_value;
    /* DSMC surface: the error of the previous step under the current estimate */
    int has_r_before;
    double r_before;        /* reference at the previous step's horizon */
    double y_before;        /* observer.y_before */
    double e;               /* error of this step, for DSMC._next_error */
    /* paper observer (controllers.observer.PaperObserver) */
    double py[3], pu[2], pp[2];
    int p_started;
    /* delay observer (controllers.observer.DelayObserver) */
    double *hist;           /* ring of ym_{k-d} .. ym_k, d + 1 */
    long hpos;
    double ym, ym1, u1;
    int has_y0;
    double y0;
    double theta, offset, c;
    double P[4];            /* row-major 2x2 */
    double p_hat;
    /* periodic observer (controllers.periodic.PeriodicObserver) */
    double period;          /* P [samples]; 0: no memory */
    long cells;             /* C, 0 without memory */
    double width;           /* P / C [samples] */
    double *mem;            /* the cells, C of them (one without memory) */
    double o1;              /* output of the first offset low-pass */
    long long k;            /* samples since the start */
    double acc;             /* innovation summed over the cell being swept */
    long nacc;
    long cell;              /* the cell being swept, -1 before the first */
    double fast;            /* the first-cycle guard's fast offset */
    double guard;           /* its weight (controllers.periodic.guard_weight); 0 otherwise */
    double rho;             /* reaching factor of this step: guard blends the delay law's */
    /* sliding mode */
    int has_r_prev;
    double r_prev;
    double u;
} pamctl;

/* Number of memory samples N = ceil(memory_s / ts) as controllers.foi.memory_samples;
 * 0 if the memory is shorter than one sample or not positive. */
long pamctl_memory_samples(double memory_s, double ts);

/* Check every parameter; on failure write a message (naming the value) into msg
 * and return PAMCTL_EPARAM. */
int pamctl_check(const pamctl_params *p, char *msg, size_t msg_len);

/* Check, allocate the ring buffers with alloc (calloc semantics) and reset.
 * On failure nothing stays allocated. */
int pamctl_init(pamctl *c, const pamctl_params *p, pamctl_calloc_fn alloc,
                pamctl_free_fn release, char *msg, size_t msg_len);

/* Back to the state before the first step (buffers kept). */
void pamctl_reset(pamctl *c);

/* One control period: measured angle y_k [deg] and reference preview samples ahead
 * [deg]. On PAMCTL_EINPUT / PAMCTL_ENUM the state and *out are unchanged. */
int pamctl_step(pamctl *c, double y_deg, double ref_ahead_deg, pamctl_out *out);

/* Outputs before the first step: u = 0 and eq. 3 at u = 0. */
void pamctl_initial_out(const pamctl_params *p, pamctl_out *out);

/* Release the buffers (safe on a zeroed or already freed controller). */
void pamctl_free(pamctl *c);

/* Eq. 4, one sample of the SOPDT model: y_(k+1) = -a1 y_k - a2 y_(k-1) + b1 u_k
 * + b2 u_(k-1) (the delay-free copy the observers and PI-Smith carry). */
double pamctl_model_next(double a1, double a2, double b1, double b2, double y, double y1,
                         double u, double u1);

/* Eq. 3: P_A = P0 - dP, P_P = P0 + dP, each clipped to [0, p_max]. */
void pamctl_split(double dp, double p0, double p_max, double *p_a, double *p_p);

#ifdef __cplusplus
}
#endif

#endif /* PAMCTL_H */
