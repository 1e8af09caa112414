/*
 * pamctl: DFISMC / DSMC control laws, step for step as controllers/ (see pamctl.h).
 *
 * Every expression keeps the operand order of the Python reference so that the
 * two agree to rounding; comments name the Python method each block mirrors.
 * Build without -ffast-math and with -ffp-contract=off (no fused multiply-add).
 */
#include "pamctl.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* ---------------------------------------------------------------- checks -- */

static int fail(char *msg, size_t len, const char *what, double got, const char *expected)
{
    if (msg != NULL && len > 0) {
        snprintf(msg, len, "%s must be %s, got %.17g", what, expected, got);
    }
    return PAMCTL_EPARAM;
}

/* A message of its own: printf-style into msg, returns PAMCTL_EPARAM. */
static int failf(char *msg, size_t len, const char *fmt, ...)
{
    va_list ap;
    if (msg != NULL && len > 0) {
        va_start(ap, fmt);
        vsnprintf(msg, len, fmt, ap);
        va_end(ap);
    }
    return PAMCTL_EPARAM;
}

/* x in [0, 1) and finite */
static int unit_open(double x) { return isfinite(x) && x >= 0.0 && x < 1.0; }

long pamctl_memory_samples(double memory_s, double ts)
{
    /* controllers.foi.memory_samples: 1.0 / 0.005 must give 200, not 201 */
    double ratio, n;
    if (!(isfinite(memory_s) && isfinite(ts) && memory_s > 0.0 && ts > 0.0)) {
        return 0;
    }
    ratio = memory_s / ts;
    n = ceil(ratio - 1e-9 * (ratio > 1.0 ? ratio : 1.0));
    if (n < 1.0 || memory_s < ts * (1.0 - 1e-9) || n > (double)PAMCTL_MAX_MEMORY_SAMPLES) {
        return 0;
    }
    return (long)n;
}

/* controllers.model.SOPDTModel.__post_init__ */
static int check_model(const pamctl_params *p, char *msg, size_t len)
{
    if (!isfinite(p->a1)) return fail(msg, len, "a1", p->a1, "finite");
    if (!isfinite(p->a2)) return fail(msg, len, "a2", p->a2, "finite");
    if (!isfinite(p->b1)) return fail(msg, len, "b1", p->b1, "finite");
    if (!isfinite(p->b2)) return fail(msg, len, "b2", p->b2, "finite");
    if (!(isfinite(p->ts) && p->ts > 0.0)) return fail(msg, len, "ts", p->ts, "> 0 [s]");
    if (p->d < 0 || p->d > 100000000L) {
        return fail(msg, len, "d", (double)p->d, "in [0, 1e8] samples");
    }
    if (p->b1 + p->b2 == 0.0) {
        return failf(msg, len, "b1 + b2 must not be zero (the model has no input gain), "
                     "got b1=%.17g, b2=%.17g", p->b1, p->b2);
    }
    return PAMCTL_OK;
}

/* controllers.smc.DFISMC.__init__ and DSMC.__init__: the surfaces */
static int check_surface(const pamctl_params *p, char *msg, size_t len)
{
    if (p->law == PAMCTL_LAW_DFISMC) {
        if (!(isfinite(p->alpha) && p->alpha > 0.0 && p->alpha <= 1.0)) {
            return fail(msg, len, "alpha", p->alpha, "in (0, 1]");
        }
        if (!(isfinite(p->k_i) && p->k_i >= 0.0)) return fail(msg, len, "K_I", p->k_i, ">= 0");
        if (!(isfinite(p->memory_s) && p->memory_s > 0.0)) {
            return fail(msg, len, "memory", p->memory_s, "> 0 [s]");
        }
        if (pamctl_memory_samples(p->memory_s, p->ts) < 1) {
            return failf(msg, len, "memory must be at least one sample (ts=%.17g s) and at "
                         "most %ld samples, got %.17g s", p->ts, PAMCTL_MAX_MEMORY_SAMPLES,
                         p->memory_s);
        }
        return PAMCTL_OK;
    }
    if (p->law == PAMCTL_LAW_DSMC) {
        if (!(isfinite(p->lam) && p->lam > -1.0)) return fail(msg, len, "lambda", p->lam, "> -1");
        if (!(isfinite(p->k_sw) && p->k_sw >= 0.0)) {
            return fail(msg, len, "K_sw", p->k_sw, ">= 0 [deg]");
        }
        return PAMCTL_OK;
    }
    return fail(msg, len, "law", (double)p->law, "0 (DFISMC) or 1 (DSMC)");
}

/* controllers._law.Law.__init__ (the limits) and smc._SlidingMode.__init__ */
static int check_law(const pamctl_params *p, char *msg, size_t len)
{
    if (!isfinite(p->u_min)) return fail(msg, len, "u_min", p->u_min, "finite [MPa]");
    if (!isfinite(p->u_max)) return fail(msg, len, "u_max", p->u_max, "finite [MPa]");
    if (!(p->u_min < p->u_max)) {
        return failf(msg, len, "u_min must be < u_max, got u_min=%.17g, u_max=%.17g MPa",
                     p->u_min, p->u_max);
    }
    if (p->variant != PAMCTL_VARIANT_DELAY && p->variant != PAMCTL_VARIANT_PAPER
        && p->variant != PAMCTL_VARIANT_REPETITIVE) {
        return fail(msg, len, "variant", (double)p->variant,
                    "0 (delay), 1 (paper) or 2 (repetitive)");
    }
    if (isnan(p->reach) || p->reach >= 1.0 || isinf(p->reach)) {
        return fail(msg, len, "reach", p->reach, "in [0, 1) (negative: the variant's default)");
    }
    return PAMCTL_OK;
}

/* controllers.periodic.PeriodicObserver.__init__ */
static int check_memory(const pamctl_params *p, char *msg, size_t len)
{
    double n;
    if (!(isfinite(p->period_s) && p->period_s >= 0.0)) {
        return fail(msg, len, "period", p->period_s, ">= 0 [s] (0: no disturbance memory)");
    }
    n = p->period_s / p->ts;
    if (p->period_s > 0.0 && !(n >= 3.0 && n <= PAMCTL_MAX_PERIOD_SAMPLES)) {
        return failf(msg, len, "period must be 3 to %.17g samples of ts=%.17g s (or 0: no "
                     "disturbance memory), got %.17g s", PAMCTL_MAX_PERIOD_SAMPLES, p->ts,
                     p->period_s);
    }
    if (!(isfinite(p->learn) && p->learn >= 0.0 && p->learn <= 1.0)) {
        return fail(msg, len, "learn", p->learn, "in [0, 1]");
    }
    if (!(isfinite(p->leak) && p->leak >= 0.0 && p->leak <= 1.0)) {
        return fail(msg, len, "leak", p->leak, "in [0, 1]");
    }
    if (p->cell_samples < 1) {
        return fail(msg, len, "cell samples", (double)p->cell_samples, ">= 1");
    }
    return PAMCTL_OK;
}

/* controllers.observer.DelayObserver.__init__ (not built for the paper variant), the
 * observer switch and the memory of the repetitive variant */
static int check_observer(const pamctl_params *p, char *msg, size_t len)
{
    if (p->variant != PAMCTL_VARIANT_PAPER && !(isfinite(p->beta) && p->beta < 1.0)) {
        return fail(msg, len, "beta", p->beta, "in [0, 1) (negative: the variant's default)");
    }
    if (p->variant != PAMCTL_VARIANT_PAPER && p->predictor != PAMCTL_PREDICTOR_GAIN
        && p->predictor != PAMCTL_PREDICTOR_HOLD) {
        return fail(msg, len, "predictor", (double)p->predictor, "0 (gain) or 1 (hold)");
    }
    if (p->disturbance_observer != 0 && p->disturbance_observer != 1) {
        return fail(msg, len, "disturbance_observer", (double)p->disturbance_observer,
                    "0 (off) or 1 (on)");
    }
    if (p->variant == PAMCTL_VARIANT_REPETITIVE && !p->disturbance_observer) {
        return failf(msg, len, "disturbance_observer=false needs variant delay or paper: the "
                     "repetitive variant's memory is its disturbance observer");
    }
    if (p->variant == PAMCTL_VARIANT_REPETITIVE) {
        int rc = check_memory(p, msg, len);
        if (rc != PAMCTL_OK) return rc;
    }
    if (!(isfinite(p->forgetting) && p->forgetting > 0.0 && p->forgetting <= 1.0)) {
        return fail(msg, len, "forgetting", p->forgetting, "in (0, 1]");
    }
    if (!(p->theta_lo > -1.0 && p->theta_lo <= 0.0 && p->theta_hi >= 0.0
          && isfinite(p->theta_hi))) {
        return fail(msg, len, "theta bounds", p->theta_lo, "-1 < lo <= 0 <= hi");
    }
    if (!(isfinite(p->p_max_rls) && p->p_max_rls > 0.0)) {
        return fail(msg, len, "RLS p_max", p->p_max_rls, "> 0");
    }
    return PAMCTL_OK;
}

/* the variants' defaults (controllers.smc._REACH, _BETA) and eq. 3 (pamsim.pressure.split) */
static int check_defaults(const pamctl_params *p, char *msg, size_t len)
{
    if (!unit_open(p->default_reach)) {
        return fail(msg, len, "default reach", p->default_reach, "in [0, 1)");
    }
    if (!unit_open(p->default_reach_repetitive)) {
        return fail(msg, len, "default reach (repetitive)", p->default_reach_repetitive,
                    "in [0, 1)");
    }
    if (!unit_open(p->default_beta)) {
        return fail(msg, len, "default beta", p->default_beta, "in [0, 1)");
    }
    if (!unit_open(p->default_beta_repetitive)) {
        return fail(msg, len, "default beta (repetitive)", p->default_beta_repetitive,
                    "in [0, 1)");
    }
    if (!(isfinite(p->p_max_mpa) && p->p_max_mpa > 0.0)) {
        return fail(msg, len, "P_max", p->p_max_mpa, "> 0 [MPa]");
    }
    if (!(p->p0_mpa >= 0.0 && p->p0_mpa <= p->p_max_mpa)) {
        return failf(msg, len, "P0 must be within [0, %.17g] MPa, got %.17g", p->p_max_mpa,
                     p->p0_mpa);
    }
    return PAMCTL_OK;
}

int pamctl_check(const pamctl_params *p, char *msg, size_t len)
{
    int rc = check_model(p, msg, len);
    if (rc == PAMCTL_OK) rc = check_surface(p, msg, len);
    if (rc == PAMCTL_OK) rc = check_law(p, msg, len);
    if (rc == PAMCTL_OK) rc = check_observer(p, msg, len);
    if (rc == PAMCTL_OK) rc = check_defaults(p, msg, len);
    return rc;
}

/* ------------------------------------------------------------ lifecycle -- */

void pamctl_free(pamctl *c)
{
    if (c == NULL || c->release == NULL) {
        return;
    }
    if (c->w != NULL) c->release(c->w);
    if (c->w_old != NULL) c->release(c->w_old);
    if (c->buf != NULL) c->release(c->buf);
    if (c->hist != NULL) c->release(c->hist);
    if (c->mem != NULL) c->release(c->mem);
    c->w = c->w_old = c->buf = c->hist = c->mem = NULL;
}

/* reach None -> 0 (paper), DEFAULT_REACH (delay) or REACH_REPETITIVE; beta None ->
 * DEFAULT_BETA (delay) or DEFAULT_BETA_PERIODIC (controllers.smc._REACH, _BETA); the
 * memory's cells, rounded half up, between 3 and MAX_CELLS (PeriodicObserver.__init__) */
static void resolve(pamctl *c, const pamctl_params *p)
{
    if (p->reach < 0.0) {
        c->reach = p->variant == PAMCTL_VARIANT_PAPER ? 0.0
                 : p->variant == PAMCTL_VARIANT_DELAY ? p->default_reach
                 : p->default_reach_repetitive;
    } else {
        c->reach = p->reach;
    }
    if (p->beta < 0.0) {
        c->beta = p->variant == PAMCTL_VARIANT_REPETITIVE ? p->default_beta_repetitive
                                                           : p->default_beta;
    } else {
        c->beta = p->beta;
    }
    if (p->variant == PAMCTL_VARIANT_REPETITIVE && p->period_s > 0.0) {
        double cells;
        c->period = p->period_s / p->ts;
        cells = floor(c->period / (double)p->cell_samples + 0.5);
        if (cells < 3.0) cells = 3.0;
        if (cells > (double)PAMCTL_MAX_CELLS) cells = (double)PAMCTL_MAX_CELLS;
        c->cells = (long)cells;
        c->width = c->period / (double)c->cells;
    }
    c->preview = (p->variant == PAMCTL_VARIANT_PAPER ? 0 : p->d) + 1;
    c->n = p->law == PAMCTL_LAW_DFISMC ? pamctl_memory_samples(p->memory_s, p->ts) : 1;
}

/* The ring buffers: the fractional integral's, the model's history, the memory's cells. */
static int allocate(pamctl *c, char *msg, size_t len)
{
    const long n = c->n, nh = c->p.d + 1;
    c->w = (double *)c->alloc((size_t)n, sizeof(double));
    c->w_old = (double *)c->alloc((size_t)n, sizeof(double));
    c->buf = (double *)c->alloc((size_t)(2 * n), sizeof(double));
    c->hist = (double *)c->alloc((size_t)nh, sizeof(double));
    c->mem = (double *)c->alloc((size_t)(c->cells > 0 ? c->cells : 1), sizeof(double));
    if (c->w == NULL || c->w_old == NULL || c->buf == NULL || c->hist == NULL
        || c->mem == NULL) {
        pamctl_free(c);
        if (msg != NULL && len > 0) {
            snprintf(msg, len, "could not allocate the ring buffers (N=%ld, d+1=%ld, C=%ld)",
                     n, nh, c->cells);
        }
        return PAMCTL_ENOMEM;
    }
    return PAMCTL_OK;
}

/* controllers.foi.fractional_weights: diff of i^alpha times ts^alpha / Gamma(alpha+1) */
static void foi_weights(pamctl *c)
{
    const long n = c->n;
    const double scale = pow(c->p.ts, c->p.alpha) / tgamma(c->p.alpha + 1.0);
    double prev = 0.0;  /* 0^alpha, alpha > 0 */
    long i;
    for (i = 0; i < n; i++) {
        double cur = pow((double)(i + 1), c->p.alpha);
        c->w[i] = (cur - prev) * scale;
        prev = cur;
    }
    for (i = 0; i < n; i++) {
        c->w_old[i] = c->w[n - 1 - i];
    }
}

int pamctl_init(pamctl *c, const pamctl_params *p, pamctl_calloc_fn alloc,
                pamctl_free_fn release, char *msg, size_t len)
{
    int rc;
    memset(c, 0, sizeof(*c));
    rc = pamctl_check(p, msg, len);
    if (rc != PAMCTL_OK) {
        return rc;
    }
    c->p = *p;
    c->alloc = alloc;
    c->release = release;
    resolve(c, p);
    rc = allocate(c, msg, len);
    if (rc != PAMCTL_OK) {
        return rc;
    }
    if (p->law == PAMCTL_LAW_DFISMC) {
        foi_weights(c);
    }
    pamctl_reset(c);
    return PAMCTL_OK;
}

void pamctl_reset(pamctl *c)
{
    long i;
    /* FractionalIntegral.reset */
    for (i = 0; i < 2 * c->n; i++) c->buf[i] = 0.0;
    c->pos = 0;
    c->foi_last = 0.0;
    c->foi_value = 0.0;
    /* DSMC._reset_surface */
    c->has_r_before = 0;
    c->r_before = 0.0;
    c->y_before = 0.0;
    c->e = 0.0;
    /* PaperObserver.reset */
    c->py[0] = c->py[1] = c->py[2] = 0.0;
    c->pu[0] = c->pu[1] = 0.0;
    c->pp[0] = c->pp[1] = 0.0;
    c->p_started = 0;
    /* DelayObserver.reset */
    for (i = 0; i < c->p.d + 1; i++) c->hist[i] = 0.0;
    c->hpos = 0;
    c->ym = c->ym1 = c->u1 = 0.0;
    c->has_y0 = 0;
    c->y0 = 0.0;
    c->theta = 0.0;
    c->offset = 0.0;
    c->P[0] = c->p.p_max_rls;
    c->P[1] = 0.0;
    c->P[2] = 0.0;
    c->P[3] = c->p.p_max_rls;
    c->c = 0.0;
    c->p_hat = 0.0;
    /* PeriodicObserver.reset */
    for (i = 0; i < (c->cells > 0 ? c->cells : 1); i++) c->mem[i] = 0.0;
    c->o1 = 0.0;
    c->k = 0;
    c->acc = 0.0;
    c->nacc = 0;
    c->cell = -1;
    c->fast = 0.0;
    c->guard = c->cells > 0 ? 1.0 : 0.0;  /* guard_weight(0, period) */
    /* _SlidingMode.reset */
    c->has_r_prev = 0;
    c->r_prev = 0.0;
    c->u = 0.0;
    c->rho = c->reach;
}

/* ------------------------------------------------- fractional integral -- */

/* FractionalIntegral.update */
static double foi_update(pamctl *c, double e)
{
    const long n = c->n;
    const double *win, *w = c->w_old;
    double dot = 0.0;
    long i;
    c->buf[c->pos] = e - c->foi_last;
    c->buf[c->pos + n] = e - c->foi_last;
    c->pos = (c->pos + 1) % n;
    c->foi_last = e;
    win = c->buf + c->pos;
    for (i = 0; i < n; i++) dot += w[i] * win[i];
    c->foi_value += dot;
    return c->foi_value;
}

/* FractionalIntegral.next_affine: Xi_{k+1} = c0 + c1 e_{k+1} */
static void foi_next_affine(const pamctl *c, double *c0, double *c1)
{
    const long n = c->n;
    const double *win = c->buf + c->pos + 1, *w = c->w_old;
    double dot = 0.0;
    long i;
    for (i = 0; i < n - 1; i++) dot += w[i] * win[i];
    *c0 = c->foi_value + dot - c->w[0] * c->foi_last;
    *c1 = c->w[0];
}

/* ------------------------------------------------------------ observers -- */

/* PaperObserver.measure */
static void paper_measure(pamctl *c, double y, double *y_now, double *a, double *b)
{
    const pamctl_params *m = &c->p;
    double yk, yk1, yk2, p_km1;
    if (!c->p_started) {
        c->py[0] = c->py[1] = c->py[2] = y;
        c->p_started = 1;
    } else {
        c->py[2] = c->py[1];
        c->py[1] = c->py[0];
        c->py[0] = y;
    }
    yk = c->py[0];
    yk1 = c->py[1];
    yk2 = c->py[2];
    p_km1 = yk + m->a1 * yk1 + m->a2 * yk2 - m->b1 * c->pu[0] - m->b2 * c->pu[1];
    c->pp[1] = c->pp[0];
    c->pp[0] = p_km1;
    c->p_hat = m->disturbance_observer ? 2.0 * c->pp[0] - c->pp[1] : 0.0;
    *a = -m->a1 * yk - m->a2 * yk1 + m->b2 * c->pu[0] + c->p_hat;
    *y_now = yk;
    c->y_before = yk1;  /* measured: no estimate in it */
    *b = m->b1;
}

/* PaperObserver.commit */
static void paper_commit(pamctl *c, double u)
{
    c->pu[1] = c->pu[0];
    c->pu[0] = u;
}

/* DelayObserver._rls: two parameters (theta, c) on the regressor (x, 1) */
static void delay_rls(pamctl *c, double x, double target)
{
    const double lam = c->p.forgetting;
    double *P = c->P;
    double px0 = P[0] * x + P[1];
    double px1 = P[2] * x + P[3];
    double den = lam + x * px0 + px1;
    double k0 = px0 / den, k1 = px1 / den;
    double err = target - (c->theta * x + c->c);
    double theta = c->theta + k0 * err;
    double tr;
    c->c += k1 * err;
    P[0] -= k0 * px0;
    P[1] -= k0 * px1;
    P[2] -= k1 * px0;
    P[3] -= k1 * px1;
    P[0] /= lam;
    P[1] /= lam;
    P[2] /= lam;
    P[3] /= lam;
    tr = P[0] + P[3];
    if (tr > 2.0 * c->p.p_max_rls) {
        double f = 2.0 * c->p.p_max_rls / tr;
        P[0] *= f;
        P[1] *= f;
        P[2] *= f;
        P[3] *= f;
    }
    if (theta < c->p.theta_lo) theta = c->p.theta_lo;  /* min(max(theta, lo), hi) */
    if (c->p.theta_hi < theta) theta = c->p.theta_hi;
    c->theta = theta;
}

/* DelayObserver._correction: the offset's low-pass, or the mismatch as measured (the
 * Smith predictor, no estimate); the starting angle as the three tails */
static double delay_correction(pamctl *c, double delta, double x, double tails[3])
{
    if (c->p.disturbance_observer) {
        c->offset = c->beta * c->offset + (1.0 - c->beta) * (delta - c->theta * x);
    } else {
        c->offset = delta;
    }
    tails[0] = tails[1] = tails[2] = c->y0;
    return c->offset;
}

/* DelayObserver._predict: the model's output times 1 + theta, the correction added */
static void deadtime_predict(pamctl *c, double base, const double tails[3], double *y_now,
                             double *a, double *b)
{
    const pamctl_params *m = &c->p;
    const double g = 1.0 + c->theta;
    double free_resp;
    *y_now = g * c->ym + base + tails[1];
    c->y_before = g * c->ym1 + base + tails[0];
    c->p_hat = m->disturbance_observer ? *y_now - (c->ym + c->y0) : 0.0;
    free_resp = -m->a1 * c->ym - m->a2 * c->ym1;
    *a = g * free_resp + base + tails[2];
    *b = g * (m->b1 + m->b2);
}

/* DelayObserver.commit */
static void delay_commit(pamctl *c, double u)
{
    const pamctl_params *m = &c->p;
    double ym_next = pamctl_model_next(m->a1, m->a2, m->b1, m->b2, c->ym, c->ym1, u, c->u1);
    c->ym1 = c->ym;
    c->ym = ym_next;
    c->u1 = u;
    c->hist[c->hpos] = ym_next;  /* ring holds ym_{k+1-d} .. ym_{k+1}: overwrite the oldest */
    c->hpos = (c->hpos + 1) % (m->d + 1);
}

/* PeriodicObserver._phase: j mod P in [0, P) */
static double periodic_phase(const pamctl *c, long long j)
{
    double ph = fmod((double)j, c->period);
    return ph < 0.0 ? ph + c->period : ph;
}

/* i mod n for i in [-n, 2n): the B-spline reads (i - 1 .. i + 2 with i in [-1, n - 1],
 * n >= 3) and the rewrite stay within one period of the cells */
static long wrap(long i, long n)
{
    return i < 0 ? i + n : i >= n ? i - n : i;
}

/* PeriodicObserver.memory: uniform cubic B-spline over the cells (bspline_weights) */
static double periodic_memory(const pamctl *c, long long j)
{
    double x, t, s, t2, t3, w0, w1, w2, w3;
    long i, n = c->cells;
    if (n == 0) {
        return 0.0;
    }
    x = periodic_phase(c, j) / c->width - 0.5;
    i = (long)floor(x);
    t = x - (double)i;
    s = 1.0 - t;
    t2 = t * t;
    t3 = t2 * t;
    w0 = s * s * s / 6.0;
    w1 = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
    w2 = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
    w3 = t3 / 6.0;
    return w0 * c->mem[wrap(i - 1, n)] + w1 * c->mem[wrap(i, n)] + w2 * c->mem[wrap(i + 1, n)]
           + w3 * c->mem[wrap(i + 2, n)];
}

/* PeriodicObserver._learn: a cell is rewritten when the phase leaves it */
static void periodic_learn(pamctl *c, long long k, double innovation)
{
    long cell, i, n = c->cells;
    double q;
    if (n == 0) {
        return;
    }
    cell = (long)(periodic_phase(c, k) / c->width);
    if (cell > n - 1) cell = n - 1;  /* min(int(...), c - 1) */
    if (cell != c->cell && c->nacc) {
        i = c->cell;
        q = PAMCTL_Q_SIDE * (c->mem[wrap(i - 1, n)] + c->mem[wrap(i + 1, n)])
            + (1.0 - 2.0 * PAMCTL_Q_SIDE) * c->mem[i];
        c->mem[i] = (1.0 - c->p.leak) * q + c->p.learn * (c->acc / (double)c->nacc);
        c->acc = 0.0;
        c->nacc = 0;
    }
    c->cell = cell;
    c->acc += innovation;
    c->nacc += 1;
}

/* controllers.periodic.guard_weight: 1 over the first period, fading to 0 over the
 * second, 0 without a memory */
static double periodic_guard(const pamctl *c, long long k)
{
    double x;
    if (c->cells == 0) {
        return 0.0;
    }
    x = (double)k / c->period;
    if (x < 1.0) {
        return 1.0;
    }
    return 0.0 >= 2.0 - x ? 0.0 : 2.0 - x;  /* max(0.0, 2.0 - x) */
}

/* PeriodicObserver._correction: the two slow low-passes, the guard's fast offset, the
 * memory's learning and the memory read ahead as the tails */
static double periodic_correction(pamctl *c, double delta, double x, double tails[3])
{
    const long long k = c->k, d = c->p.d;
    const double innovation = delta - c->theta * x;
    double w;
    c->o1 = c->beta * c->o1 + (1.0 - c->beta) * innovation;
    c->offset = c->beta * c->offset + (1.0 - c->beta) * c->o1;
    c->fast = c->p.default_beta * c->fast + (1.0 - c->p.default_beta) * innovation;
    periodic_learn(c, k, innovation);
    w = c->guard = periodic_guard(c, k);
    tails[0] = periodic_memory(c, k + d - 1);
    tails[1] = periodic_memory(c, k + d);
    tails[2] = periodic_memory(c, k + d + 1);
    return (w * c->fast + (1.0 - w) * c->offset) + c->y0;
}

/* DelayObserver.measure: the one measurement step of the dead-time observers (delay and
 * repetitive variants); the repetitive one takes what its memory expects out of the
 * mismatch (PeriodicObserver._mismatch) */
static void deadtime_measure(pamctl *c, double y, double *y_now, double *a, double *b)
{
    const pamctl_params *m = &c->p;
    const int periodic = m->variant == PAMCTL_VARIANT_REPETITIVE;
    double ym_d, x, delta, base, tails[3];
    if (!c->has_y0) {
        c->y0 = y;  /* the model is linear about the starting angle */
        c->has_y0 = 1;
    }
    ym_d = c->hist[c->hpos] + c->y0;
    x = ym_d - c->y0;
    delta = periodic ? y - ym_d - periodic_memory(c, c->k) : y - ym_d;
    if (m->disturbance_observer && m->predictor == PAMCTL_PREDICTOR_GAIN) {
        delay_rls(c, x, delta);
    }
    base = periodic ? periodic_correction(c, delta, x, tails)
                    : delay_correction(c, delta, x, tails);
    deadtime_predict(c, base, tails, y_now, a, b);
}

/* ----------------------------------------------------------------- step -- */

double pamctl_model_next(double a1, double a2, double b1, double b2, double y, double y1,
                         double u, double u1)
{
    return -a1 * y - a2 * y1 + b1 * u + b2 * u1;
}

void pamctl_split(double dp, double p0, double p_max, double *p_a, double *p_p)
{
    /* pamsim.pressure.split: min(max(x, 0), p_max) */
    double a = p0 - dp, p = p0 + dp;
    if (0.0 > a) a = 0.0;
    if (p_max < a) a = p_max;
    if (0.0 > p) p = 0.0;
    if (p_max < p) p = p_max;
    *p_a = a;
    *p_p = p;
}

void pamctl_initial_out(const pamctl_params *p, pamctl_out *out)
{
    memset(out, 0, sizeof(*out));
    pamctl_split(0.0, p->p0_mpa, p->p_max_mpa, &out->p_a, &out->p_p);
}

/* What a step changes before its commit, to undo it when the result is not finite: the
 * controller, and the ring slot and memory cell a step may write. */
typedef struct {
    pamctl state;
    long slot, cell;
    double slot0, slot1, cell_value;
} step_undo;

static void undo_save(const pamctl *c, step_undo *u)
{
    u->state = *c;
    u->slot = c->pos;
    u->cell = c->cell;
    u->slot0 = u->slot1 = u->cell_value = 0.0;
    if (c->p.law == PAMCTL_LAW_DFISMC) {
        u->slot0 = c->buf[u->slot];
        u->slot1 = c->buf[u->slot + c->n];
    }
    if (u->cell >= 0 && c->cells > 0) {
        u->cell_value = c->mem[u->cell];  /* the one cell periodic_learn may rewrite */
    }
}

static void undo_restore(pamctl *c, const step_undo *u)
{
    *c = u->state;
    if (c->p.law == PAMCTL_LAW_DFISMC) {
        c->buf[u->slot] = u->slot0;
        c->buf[u->slot + c->n] = u->slot1;
    }
    if (u->cell >= 0 && c->cells > 0) {
        c->mem[u->cell] = u->cell_value;
    }
}

/* DFISMC._surface and _next_error, DSMC._surface and _next_error: S_k from the error,
 * and the error at k + 1 that makes the reaching law hold */
static double surface(pamctl *c, double e, double *e_next)
{
    double s;
    if (c->p.law == PAMCTL_LAW_DFISMC) {
        double c0, c1;
        s = e + c->p.k_i * foi_update(c, e);
        foi_next_affine(c, &c0, &c1);
        *e_next = (c->rho * s - c->p.k_i * c0) / (1.0 + c->p.k_i * c1);
    } else {
        /* e_before = r_before - observer.y_before */
        double e_before = c->has_r_before ? c->r_before - c->y_before : e;
        double sign;
        c->e = e;
        s = (e - e_before) + c->p.lam * e;
        sign = s != 0.0 ? copysign(1.0, s) : 0.0;
        *e_next = (c->rho * s - c->p.k_sw * sign + c->e) / (1.0 + c->p.lam);
    }
    return s;
}

/* The applied input: the observer's commit (PeriodicObserver.commit: the same, and
 * k + 1) and the step's references kept for the next one */
static void commit(pamctl *c, double u, double r_now, double r_next)
{
    if (c->p.variant == PAMCTL_VARIANT_PAPER) {
        paper_commit(c, u);
    } else {
        delay_commit(c, u);
        c->k += 1;
    }
    c->r_before = r_now;
    c->has_r_before = 1;
    c->r_prev = r_next;
    c->has_r_prev = 1;
    c->u = u;
}

/* controllers.smc._SlidingMode.step */
int pamctl_step(pamctl *c, double y, double r_next, pamctl_out *out)
{
    step_undo undo;
    double r_now, y_now, a, b, e, s, e_next, u_raw, u;
    if (c->buf == NULL || c->hist == NULL) {
        return PAMCTL_ESTATE;
    }
    if (!isfinite(y) || !isfinite(r_next)) {
        return PAMCTL_EINPUT;  /* MeasurementError: state unchanged */
    }
    undo_save(c, &undo);
    r_now = c->has_r_prev ? c->r_prev : r_next;
    if (c->p.variant == PAMCTL_VARIANT_PAPER) {
        paper_measure(c, y, &y_now, &a, &b);
    } else {
        deadtime_measure(c, y, &y_now, &a, &b);
    }
    /* the first-cycle guard blends in the delay law's reaching factor */
    c->rho = c->guard * c->p.default_reach + (1.0 - c->guard) * c->reach;
    e = r_now - y_now;
    s = surface(c, e, &e_next);
    u_raw = (r_next - e_next - a) / b;
    if (!isfinite(u_raw) || !isfinite(s) || !isfinite(c->p_hat)) {
        undo_restore(c, &undo);
        return PAMCTL_ENUM;
    }
    u = c->p.u_min > u_raw ? c->p.u_min : u_raw;  /* min(max(u_raw, u_min), u_max) */
    if (c->p.u_max < u) u = c->p.u_max;
    commit(c, u, r_now, r_next);
    out->u = u;
    out->u_raw = u_raw;
    out->e = e;
    out->s = s;
    out->p_hat = c->p_hat;
    out->y_pred = y_now;
    pamctl_split(u, c->p.p0_mpa, c->p.p_max_mpa, &out->p_a, &out->p_p);
    return PAMCTL_OK;
}
