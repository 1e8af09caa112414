/*
 * The controller model of DFISMC.fmu and DSMC.fmu: the pamfmu_model_* hooks of
 * instance.h over the control-law core (pamctl.c). config.h maps the variables onto
 * pamctl_params and pamctl_out (pamfmu_load_params, pamfmu_store_outputs).
 */
#define PAMFMU_MODEL_IMPLEMENTATION
#include "instance.h"
#include "pamctl.h"

#include <string.h>

#define CTL(inst) ((pamctl *)(inst)->model)

/* u_k is computed at t_k from y_k and r_ahead there, and shows right after t_k. */
unsigned pamfmu_model_output_delay(void) { return 0; }

void pamfmu_model_idle_outputs(pamfmu *inst)
{
    pamctl_params p;
    pamctl_out out;
    memset(&p, 0, sizeof(p));
    pamfmu_load_params(inst->real, inst->ints, &p);
    pamctl_initial_out(&p, &out);
    pamfmu_store_outputs(&out, inst->real);
}

pamfmu_status pamfmu_model_start(pamfmu *inst)
{
    pamctl_params p;
    pamctl_out out;
    pamctl *c;
    char msg[400];
    int rc;
    memset(&p, 0, sizeof(p));
    pamfmu_load_params(inst->real, inst->ints, &p);
    c = (pamctl *)inst->alloc(1, sizeof(pamctl));
    if (c == NULL) {
        PAMFMU_LOG_ERROR(inst, "out of memory for the controller");
        return PAMFMU_ERROR;
    }
    msg[0] = '\0';
    rc = pamctl_init(c, &p, inst->alloc, inst->release, msg, sizeof(msg));
    if (rc != PAMCTL_OK) {
        inst->release(c);
        PAMFMU_LOG_ERROR(inst, "invalid parameters: %s", msg);
        return PAMFMU_ERROR;
    }
    inst->model = c;
    inst->ints[VR_preview] = c->preview;
    pamctl_initial_out(&p, &out);
    pamfmu_store_outputs(&out, inst->real);
    pamfmu_log(inst, PAMFMU_OK, "logEvents", "initialised: N=%ld memory samples, preview=%ld",
               c->n, c->preview);
    return PAMFMU_OK;
}

pamfmu_status pamfmu_model_step(pamfmu *inst, double t)
{
    pamctl_out out;
    int rc = pamctl_step(CTL(inst), inst->held[VR_y], inst->held[VR_r_ahead], &out);
    if (rc == PAMCTL_EINPUT) {
        PAMFMU_LOG_ERROR(inst, "inputs must be finite, got y = %g deg, r_ahead = %g deg",
                         inst->held[VR_y], inst->held[VR_r_ahead]);
        return PAMFMU_ERROR;
    }
    if (rc != PAMCTL_OK) {
        PAMFMU_LOG_ERROR(inst, "the control law gave a non-finite value at t = %.17g s (y = %g "
                         "deg, r_ahead = %g deg); outputs and state unchanged", t,
                         inst->held[VR_y], inst->held[VR_r_ahead]);
        return PAMFMU_ERROR;
    }
    pamfmu_store_outputs(&out, inst->real);
    return PAMFMU_OK;
}

void pamfmu_model_stop(pamfmu *inst)
{
    if (inst->model != NULL) {
        pamctl_free(CTL(inst));
        inst->release(inst->model);
        inst->model = NULL;
    }
}

int pamfmu_model_calculated(const pamfmu *inst, unsigned vr, long long *value)
{
    if (vr != VR_preview) return 0;
    if (inst->model != NULL) {
        *value = CTL(inst)->preview;
    } else {
        *value = inst->ints[VR_variant] == PAMCTL_VARIANT_PAPER ? 1 : inst->ints[VR_d] + 1;
    }
    return 1;
}
