/*
 * The rig model of PAMRig.fmu: the pamfmu_model_* hooks of instance.h over MuJoCo, the
 * rig's plugins (mjcf/plugin/pam.c, compiled into this binary) and the host side
 * (pamrig.c).
 *
 * ExitInitializationMode registers pamsim's MuJoCo plugins (unless the process has
 * them already, a Python host that loaded pamsim's plugin library), loads the compiled
 * model from resources/ (written at build time by pamsim.plant.build_model, so the
 * model is the Python plant's, edit for edit), binds its plugin instances to the
 * plugins' slots in this process, gives the load body the mass load_kg, and resets the
 * rig. Each instance has its own mjModel and mjData (the load is written into the
 * model). config.h (generated from the rig's variable table) maps the variables onto
 * pamrig_config and the outputs, and checks every plant parameter against the bounds of
 * PlantParams and against the compiled model.
 */
#define PAMFMU_MODEL_IMPLEMENTATION
#include "instance.h"
#include "pam.h"
#include "pamrig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#endif

typedef struct {
    mjModel *m;
    mjData *d;
    pamrig rig;
} rig_run;

#define RUN(inst) ((rig_run *)(inst)->model)

/* The period from t_k on dP_k and tau_ext_k ends in the state at t_(k+1), which shows
 * from t_(k+1) on: between two instants the outputs are those of the last one. */
unsigned pamfmu_model_output_delay(void) { return 1; }

void pamfmu_model_idle_outputs(pamfmu *inst)
{
    pamrig_config cfg;
    double state[PAMRIG_N_STATE];
    memset(&cfg, 0, sizeof(cfg));
    pamfmu_load_config(inst->real, inst->ints, &cfg);
    pamrig_idle_state(&cfg, inst->real[VR_theta0], state);
    pamfmu_store_outputs(inst->real[VR_theta0], state, inst->real);
}

/* The load: the model was compiled with PAMRIG_REF_LOAD_KG at the load site; its mass and
 * inertia (a sphere's, proportional to its mass) are scaled to load_kg, and the
 * quantities MuJoCo derives from the masses are computed again (mj_setConst), as the
 * compiler does. */
static int set_load(pamfmu *inst, mjModel *m, mjData *d, double load_kg)
{
    int b = mj_name2id(m, mjOBJ_BODY, PAMRIG_LOAD_BODY), i;
    double scale = load_kg / PAMRIG_REF_LOAD_KG;
    if (b < 0) {
        PAMFMU_LOG_ERROR(inst, "the compiled model has no body %s for the load",
                         PAMRIG_LOAD_BODY);
        return 0;
    }
    m->body_mass[b] = load_kg;
    for (i = 0; i < 3; i++) m->body_inertia[3 * b + i] *= scale;
    mj_setConst(m, d);
    return 1;
}

/* MuJoCo's warnings kept from the importer's terminal and working folder.
 *
 * Without a handler MuJoCo prints each warning on stdout and appends it to
 * MUJOCO_LOG.TXT in the importer's working folder. The rig reads the same warnings from
 * mjData.warning and reports them through the FMU's logger (pamrig.c), so while an
 * instance lives a handler that keeps the last text is installed, unless the process
 * has one already (a host sharing this libmujoco, such as pamsim's Python side). The
 * last instance to go removes it again: the library may be unloaded before libmujoco. */
static char last_warning[200];
static int quiet_users = 0;
typedef void (*warning_fn)(const char *);

static void keep_warning(const char *text)
{
    snprintf(last_warning, sizeof(last_warning), "%s", text != NULL ? text : "");
}

static warning_fn *warning_hook(void);

static void quiet_begin(void)
{
    warning_fn *hook = warning_hook();
    if (hook == NULL) return;
    if (*hook == NULL) *hook = keep_warning;
    if (*hook == keep_warning) quiet_users++;
}

static void quiet_end(void)
{
    warning_fn *hook = warning_hook();
    if (hook == NULL || *hook != keep_warning || quiet_users <= 0) return;
    if (--quiet_users == 0) *hook = NULL;
}

static void free_run(rig_run *run, pamfmu_free_fn release)
{
    quiet_end();
    if (run->d != NULL) mj_deleteData(run->d);
    if (run->m != NULL) mj_deleteModel(run->m);
    release(run);
}

#if defined(_WIN32)
static HMODULE mujoco_dll = NULL;

/* A delay-loaded DLL's data cannot be imported: the hook's address is looked up. */
static warning_fn *warning_hook(void)
{
    return mujoco_dll != NULL
        ? (warning_fn *)(void *)GetProcAddress(mujoco_dll, "mju_user_warning") : NULL;
}

/* The win64 binary imports MuJoCo through a delay-load library: nothing of mujoco.dll is
 * resolved until the first MuJoCo call. An importer's LoadLibrary of PAMRig.dll does not
 * search the folder the DLL lies in, so mujoco.dll (bundled beside it) is loaded here by
 * its full path first; the delay-load helper then finds it already in the process. */
static int load_mujoco(pamfmu *inst)
{
    wchar_t path[MAX_PATH + 16], *slash, *back;
    HMODULE self = NULL;
    DWORD n;
    if (mujoco_dll != NULL) return 1;
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS
                            | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(const void *)&mujoco_dll, &self)
        || (n = GetModuleFileNameW(self, path, MAX_PATH)) == 0 || n >= MAX_PATH) {
        PAMFMU_LOG_ERROR(inst, "cannot find the folder of the PAMRig binary (Windows error "
                         "%lu) to load mujoco.dll from", (unsigned long)GetLastError());
        return 0;
    }
    slash = wcsrchr(path, L'/');
    back = wcsrchr(path, L'\\');
    if (back != NULL && (slash == NULL || back > slash)) slash = back;
    wcscpy(slash != NULL ? slash + 1 : path, L"mujoco.dll");
    mujoco_dll = LoadLibraryW(path);
    if (mujoco_dll == NULL) {
        PAMFMU_LOG_ERROR(inst, "cannot load %ls (Windows error %lu): MuJoCo %s needs the "
                         "Microsoft Visual C++ 2015-2022 runtime (MSVCP140.dll, "
                         "VCRUNTIME140.dll, VCRUNTIME140_1.dll)", path,
                         (unsigned long)GetLastError(), PAMRIG_MUJOCO_VERSION);
        return 0;
    }
    return 1;
}
#else
static warning_fn *warning_hook(void) { return &mju_user_warning; }

static int load_mujoco(pamfmu *inst)
{
    (void)inst;
    return 1;  /* libmujoco.so is found through the binary's $ORIGIN run path */
}
#endif

/* The compiled model with its plugin instances bound to this process's slots.
 *
 * A model file stores each plugin instance as the slot its plugin had in the process
 * that saved it, and mj_loadModel refuses slots that do not fit this process. The build
 * saved marks there (pamsim.fmi.rig_description.save_model) and says where they are and
 * which plugin each instance is; the file is read, the marks replaced by this
 * process's slots of pamsim.muscle and pamsim.joint, and the model loaded from memory. */
static mjModel *load_model(pamfmu *inst, const char *path)
{
    static const int roles[] = PAMRIG_PLUGIN_ROLES;
    int slots[2] = {-1, -1}, i;
    long size;
    unsigned char *buf;
    mjModel *m = NULL;
    mjVFS vfs;
    FILE *f;
    if (pamsim_register_plugins() != 0
        || !mjp_getPlugin(PAMSIM_MUSCLE_PLUGIN, &slots[0])
        || !mjp_getPlugin(PAMSIM_JOINT_PLUGIN, &slots[1])) {
        PAMFMU_LOG_ERROR(inst, "pamsim's MuJoCo plugins could not be registered (MuJoCo %s "
                         "running, the FMU was built for %s; or the process holds another "
                         "version of them)", mj_versionString(), PAMRIG_MUJOCO_VERSION);
        return NULL;
    }
    f = fopen(path, "rb");
    if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0
        || fseek(f, 0, SEEK_SET) != 0) {
        if (f != NULL) fclose(f);
        PAMFMU_LOG_ERROR(inst, "cannot read the compiled rig model %s", path);
        return NULL;
    }
    buf = (unsigned char *)inst->alloc((size_t)size + 1, 1);
    if (buf == NULL || size > 0x7fffffffL
        || size < PAMRIG_PLUGIN_OFFSET + 4L * PAMRIG_N_PLUGIN
        || fread(buf, 1, (size_t)size, f) != (size_t)size) {
        fclose(f);
        if (buf != NULL) inst->release(buf);
        PAMFMU_LOG_ERROR(inst, "cannot read the compiled rig model %s (%ld bytes)", path, size);
        return NULL;
    }
    fclose(f);
    for (i = 0; i < PAMRIG_N_PLUGIN; i++) {
        int slot = slots[roles[i]];
        memcpy(buf + PAMRIG_PLUGIN_OFFSET + 4 * i, &slot, sizeof(int));
    }
    mj_defaultVFS(&vfs);
    if (mj_addBufferVFS(&vfs, PAMRIG_MODEL_FILE, buf, (int)size) == 0) {
        m = mj_loadModel(PAMRIG_MODEL_FILE, &vfs);
    }
    mj_deleteVFS(&vfs);
    inst->release(buf);
    return m;
}

static rig_run *load_run(pamfmu *inst, double load_kg)
{
    char path[4096];
    rig_run *run;
    if (!load_mujoco(inst)) return NULL;
    if (inst->resources == NULL) {
        PAMFMU_LOG_ERROR(inst, "no resource location: the compiled rig model %s is in the "
                         "FMU's resources/ folder", PAMRIG_MODEL_FILE);
        return NULL;
    }
    if (strlen(inst->resources) + strlen(PAMRIG_MODEL_FILE) + 1 > sizeof(path)) {
        PAMFMU_LOG_ERROR(inst, "resource path too long: %s", inst->resources);
        return NULL;
    }
    snprintf(path, sizeof(path), "%s%s", inst->resources, PAMRIG_MODEL_FILE);
    run = (rig_run *)inst->alloc(1, sizeof(rig_run));
    if (run == NULL) {
        PAMFMU_LOG_ERROR(inst, "out of memory for the rig");
        return NULL;
    }
    quiet_begin();
    last_warning[0] = '\0';
    run->m = load_model(inst, path);
    run->d = run->m != NULL ? mj_makeData(run->m) : NULL;
    if (run->d == NULL) {
        PAMFMU_LOG_ERROR(inst, "cannot load the compiled rig model %s (MuJoCo %s%s%s)", path,
                         mj_versionString(), last_warning[0] ? ": " : "", last_warning);
        free_run(run, inst->release);
        return NULL;
    }
    if (!set_load(inst, run->m, run->d, load_kg)) {
        free_run(run, inst->release);
        return NULL;
    }
    return run;
}

pamfmu_status pamfmu_model_start(pamfmu *inst)
{
    pamrig_config cfg;
    rig_run *run;
    double y, state[PAMRIG_N_STATE], load_kg = inst->real[VR_load_kg];
    char msg[600];
    int rc;
    memset(&cfg, 0, sizeof(cfg));
    pamfmu_load_config(inst->real, inst->ints, &cfg);
    msg[0] = '\0';
    if (pamfmu_check_plant(inst->real, inst->ints, msg, sizeof(msg))) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: %s", msg);
        return PAMFMU_ERROR;
    }
    if (!(isfinite(load_kg) && load_kg >= 0.0)) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: load_kg must be a mass >= 0 kg, got %.17g",
                         load_kg);
        return PAMFMU_ERROR;
    }
    run = load_run(inst, load_kg);
    if (run == NULL) return PAMFMU_ERROR;
    rc = pamrig_init(&run->rig, &cfg, run->m, run->d, msg, sizeof(msg));
    if (rc == PAMRIG_OK) {
        rc = pamrig_reset(&run->rig, inst->real[VR_theta0], &y, msg, sizeof(msg));
    }
    if (rc != PAMRIG_OK) {
        PAMFMU_LOG_ERROR(inst, "invalid parameters: %s", msg);
        free_run(run, inst->release);
        return PAMFMU_ERROR;
    }
    inst->model = run;
    pamrig_state(&run->rig, state);
    pamfmu_store_outputs(y, state, inst->real);
    pamfmu_log(inst, PAMFMU_OK, "logEvents", "initialised: %d physics steps per period, "
               "load %g kg, MuJoCo %s", run->rig.nsub, load_kg, mj_versionString());
    return PAMFMU_OK;
}

pamfmu_status pamfmu_model_step(pamfmu *inst, double t)
{
    rig_run *run = RUN(inst);
    double y, state[PAMRIG_N_STATE];
    char msg[400];
    int rc = pamrig_step_dp(&run->rig, inst->held[VR_dP], inst->held[VR_tau_ext], &y, msg,
                            sizeof(msg));
    if (rc != PAMRIG_OK) {
        PAMFMU_LOG_ERROR(inst, "doStep at t = %.17g s: %s%s", t, msg,
                         rc == PAMRIG_EPHYSICS ? " (the run is over: reset the instance)" : "");
        return PAMFMU_ERROR;
    }
    pamrig_state(&run->rig, state);
    pamfmu_store_outputs(y, state, inst->real);
    return PAMFMU_OK;
}

void pamfmu_model_stop(pamfmu *inst)
{
    if (inst->model != NULL) {
        free_run(RUN(inst), inst->release);
        inst->model = NULL;
    }
}

int pamfmu_model_calculated(const pamfmu *inst, unsigned vr, long long *value)
{
    (void)inst;
    (void)vr;
    (void)value;
    return 0;  /* the rig has no calculated parameters */
}
