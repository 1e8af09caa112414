/*
 * pamvec: many MuJoCo rigs advanced by one control period each, in one call.
 *
 * For every rig i: both muscle pressures [Pa] written into d[i]->ctrl (anterior,
 * posterior), no external joint torque, nsub calls of mj_step, then the joint angle
 * [rad] read into qpos[i]. pamsim.plant.Plant does the same per period in Python, so
 * a rig stepped here follows the Python plant's trajectory exactly. The rigs may be
 * split over nthread threads (each rig is touched by one thread only).
 *
 * Return value: 0, or 1 + the index of the first rig whose step failed, with *kind
 * set to 1 (MuJoCo raised a warning: the simulation became unstable) or 2 (a
 * non-finite angle or velocity).
 */
#include <math.h>
#include <pthread.h>
#include <stddef.h>

#include <mujoco/mujoco.h>

#if defined(__GNUC__)
#define PAMVEC_API __attribute__((visibility("default")))
#else
#define PAMVEC_API
#endif

typedef struct {
    mjModel **m;
    mjData **d;
    const double *ctrl;
    double *qpos;
    long lo, hi;
    int nsub;
    long bad;
    int kind;
} pamvec_job;

static int rig_failed(const mjData *d) {
    for (int j = 0; j < mjNWARNING; j++) {
        if (d->warning[j].number) {
            return 1;
        }
    }
    if (!isfinite(d->qpos[0]) || !isfinite(d->qvel[0])) {
        return 2;
    }
    return 0;
}

static void *run_job(void *arg) {
    pamvec_job *job = (pamvec_job *)arg;
    job->bad = -1;
    job->kind = 0;
    for (long i = job->lo; i < job->hi; i++) {
        mjModel *m = job->m[i];
        mjData *d = job->d[i];
        d->qfrc_applied[0] = 0.0;
        d->ctrl[0] = job->ctrl[2 * i];
        d->ctrl[1] = job->ctrl[2 * i + 1];
        for (int s = 0; s < job->nsub; s++) {
            mj_step(m, d);
        }
        job->qpos[i] = d->qpos[0];
        int kind = rig_failed(d);
        if (kind && job->bad < 0) {
            job->bad = i;
            job->kind = kind;
        }
    }
    return NULL;
}

#define PAMVEC_MAX_THREADS 64

PAMVEC_API long pamvec_step(mjModel **m, mjData **d, long n, const double *ctrl, int nsub,
                            int nthread, double *qpos, int *kind) {
    pamvec_job jobs[PAMVEC_MAX_THREADS];
    pthread_t threads[PAMVEC_MAX_THREADS];
    int started[PAMVEC_MAX_THREADS] = {0};
    if (nthread < 1) nthread = 1;
    if (nthread > PAMVEC_MAX_THREADS) nthread = PAMVEC_MAX_THREADS;
    if (nthread > n) nthread = (int)(n > 0 ? n : 1);
    for (int t = 0; t < nthread; t++) {
        pamvec_job job = {m, d, ctrl, qpos, n * t / nthread, n * (t + 1) / nthread, nsub,
                          -1, 0};
        jobs[t] = job;
    }
    for (int t = 1; t < nthread; t++) {  /* the calling thread takes the first share */
        started[t] = pthread_create(&threads[t], NULL, run_job, &jobs[t]) == 0;
        if (!started[t]) run_job(&jobs[t]);
    }
    run_job(&jobs[0]);
    for (int t = 1; t < nthread; t++) {
        if (started[t]) pthread_join(threads[t], NULL);
    }
    *kind = 0;
    for (int t = 0; t < nthread; t++) {
        if (jobs[t].bad >= 0) {
            *kind = jobs[t].kind;
            return jobs[t].bad + 1;
        }
    }
    return 0;
}
