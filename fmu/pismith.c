/*
 * pismith: the PI-Smith baseline, step for step as controllers/smith.py (see pismith.h).
 * Build without -ffast-math and with -ffp-contract=off (no fused multiply-add).
 */
#include "pismith.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int fail(char *msg, size_t len, const char *what, double got, const char *expected)
{
    if (msg != NULL && len > 0) {
        snprintf(msg, len, "PI-Smith: %s must be %s, got %.17g", what, expected, got);
    }
    return PAMCTL_EPARAM;
}

/* controllers.model.SOPDTModel, _law.Law and smith.PISmith.__init__ */
static int check(const pismith_params *p, char *msg, size_t len)
{
    if (!(isfinite(p->a1) && isfinite(p->a2))) return fail(msg, len, "a1, a2", p->a1, "finite");
    if (!(isfinite(p->b1) && isfinite(p->b2) && p->b1 + p->b2 != 0.0)) {
        return fail(msg, len, "b1 + b2", p->b1 + p->b2, "finite and not 0");
    }
    if (p->d < 0 || p->d > 100000000L) return fail(msg, len, "d", (double)p->d, "in [0, 1e8]");
    if (!(isfinite(p->ts) && p->ts > 0.0)) return fail(msg, len, "ts", p->ts, "> 0 [s]");
    if (!(isfinite(p->u_min) && isfinite(p->u_max) && p->u_min < p->u_max)) {
        return fail(msg, len, "u_min", p->u_min, "finite and < u_max [MPa]");
    }
    if (!(isfinite(p->kp) && p->kp >= 0.0)) return fail(msg, len, "kp", p->kp, ">= 0");
    if (!(isfinite(p->ti_s) && p->ti_s > 0.0)) return fail(msg, len, "ti_s", p->ti_s, "> 0 [s]");
    if (!(isfinite(p->tt_s) && p->tt_s > 0.0)) return fail(msg, len, "tt_s", p->tt_s, "> 0 [s]");
    if (!(p->feedforward >= 0.0 && p->feedforward <= 1.0)) {
        return fail(msg, len, "feedforward", p->feedforward, "in [0, 1]");
    }
    return PAMCTL_OK;
}

int pismith_init(pismith *c, const pismith_params *p, pamctl_calloc_fn alloc,
                 pamctl_free_fn release, char *msg, size_t len)
{
    int rc;
    memset(c, 0, sizeof(*c));
    rc = check(p, msg, len);
    if (rc != PAMCTL_OK) return rc;
    c->p = *p;
    c->alloc = alloc;
    c->release = release;
    c->ring = (double *)alloc((size_t)(p->d + 1), sizeof(double));
    if (c->ring == NULL) {
        if (msg != NULL && len > 0) {
            snprintf(msg, len, "PI-Smith: could not allocate its history (d+1=%ld)", p->d + 1);
        }
        return PAMCTL_ENOMEM;
    }
    pismith_reset(c);
    return PAMCTL_OK;
}

void pismith_reset(pismith *c)
{
    long i;
    for (i = 0; i < c->p.d + 1; i++) c->ring[i] = 0.0;  /* DelayFreeCopy.reset */
    c->pos = 0;
    c->now = c->before = c->u1 = 0.0;
    c->has_r = 0;
    c->r_before = c->r_now = 0.0;
    c->i = 0.0;
}

void pismith_free(pismith *c)
{
    if (c != NULL && c->release != NULL && c->ring != NULL) c->release(c->ring);
    if (c != NULL) c->ring = NULL;
}

/* DelayFreeCopy.commit: one sample on the applied input */
static void model_commit(pismith *c, double u)
{
    const pismith_params *m = &c->p;
    double ym_next = pamctl_model_next(m->a1, m->a2, m->b1, m->b2, c->now, c->before, u,
                                       c->u1);
    c->before = c->now;
    c->now = ym_next;
    c->u1 = u;
    c->ring[c->pos] = ym_next;  /* the ring holds ym_{k+1-d} .. ym_{k+1} */
    c->pos = (c->pos + 1) % (m->d + 1);
}

/* PISmith.step */
int pismith_step(pismith *c, double y, double r_next, pamctl_out *out)
{
    const pismith_params *m = &c->p;
    double r_before, r_now, mismatch, y_hat, e, u_ff, u_raw, u;
    if (c->ring == NULL) return PAMCTL_ESTATE;
    if (!isfinite(y) || !isfinite(r_next)) return PAMCTL_EINPUT;
    r_before = c->has_r ? c->r_before : r_next;
    r_now = c->has_r ? c->r_now : r_next;
    mismatch = y - c->ring[c->pos];
    y_hat = c->now + mismatch;
    e = r_now - y_hat;
    u_ff = (r_next + m->a1 * r_now + m->a2 * r_before) / (m->b1 + m->b2);
    u_raw = m->feedforward * u_ff + m->kp * e + c->i;
    u = m->u_min > u_raw ? m->u_min : u_raw;  /* min(max(u_raw, u_min), u_max) */
    if (m->u_max < u) u = m->u_max;
    if (!isfinite(u)) return PAMCTL_ENUM;  /* NaN: the loop's NonFiniteOutput */
    c->i = c->i + m->ts * (m->kp * e / m->ti_s + (u - u_raw) / m->tt_s);
    model_commit(c, u);
    c->r_before = r_now;
    c->r_now = r_next;
    c->has_r = 1;
    out->u = u;
    out->u_raw = u_raw;
    out->e = e;
    out->s = NAN;
    out->p_hat = mismatch;
    out->y_pred = y_hat;
    pamctl_split(u, m->p0_mpa, m->p_max_mpa, &out->p_a, &out->p_p);
    return PAMCTL_OK;
}
