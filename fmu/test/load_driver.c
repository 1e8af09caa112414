/*
 * An FMI importer in miniature: loads an FMU's binary at run time (dlopen on Linux,
 * LoadLibrary on Windows), as a tool does, and co-simulates it from a plan; for the
 * tests that compare an FMU's win64 binary (under wine) with its linux64 one
 * (tests/test_fmu_win64.py). The same source builds for both platforms.
 *
 * Build: cc -std=c99 -DDRIVER_FMI=2|3 load_driver.c -I<fmpy>/c-code -o driver [-ldl]
 *        x86_64-w64-mingw32-gcc -std=c99 -DDRIVER_FMI=2|3 load_driver.c -I... -o driver.exe
 * Usage: driver PLAN OUT
 *   PLAN is text, one item a line:
 *     binary PATH          the shared library
 *     token TOKEN          the instantiation token (GUID)
 *     resources LOCATION   FMI 2: a file: URI; FMI 3: a path ending in a separator
 *     real VR VALUE        a Real/Float64 parameter set in initialisation mode (repeatable)
 *     int VR VALUE         an Integer/Int32 parameter (repeatable)
 *     enum VR VALUE        an Enumeration parameter (FMI 3: Int64; repeatable)
 *     bool VR 0|1          a Boolean parameter (repeatable)
 *     inputs N VR...       the Real inputs set before each step
 *     outputs N VR...      the Real outputs written after each step
 *     steps K H            K steps of H seconds from t = 0, then K lines of N inputs
 *   OUT gets one line per communication point (before the first step, then after each):
 *   the outputs with 17 significant digits. Exit code 0, or 1 with the failing call.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
typedef HMODULE library;
static library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(library lib, const char *name)
{
    return (void *)(size_t)GetProcAddress(lib, name);
}
#else
#include <dlfcn.h>
typedef void *library;
static library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(library lib, const char *name) { return dlsym(lib, name); }
#endif

#if DRIVER_FMI == 2
#include "fmi2FunctionTypes.h"
#elif DRIVER_FMI == 3
#include "fmi3FunctionTypes.h"
#else
#error "define DRIVER_FMI as 2 or 3"
#endif

#define MAX_VARS 64
#define MAX_TEXT 4096

typedef struct {
    char kind;  /* r(eal), i(nt), e(num), b(ool) */
    unsigned vr;
    double value;
} param;

typedef struct {
    char binary[MAX_TEXT], token[MAX_TEXT], resources[MAX_TEXT];
    param params[MAX_VARS];
    int n_params, n_in, n_out;
    unsigned in[MAX_VARS], out[MAX_VARS];
    long steps;
    double h;
} plan;

static void fail(const char *what)
{
    fprintf(stderr, "load_driver: %s\n", what);
    exit(1);
}

static int read_vrs(FILE *f, int *n, unsigned *vrs)
{
    int i;
    if (fscanf(f, "%d", n) != 1 || *n < 0 || *n > MAX_VARS) return 0;
    for (i = 0; i < *n; i++) {
        if (fscanf(f, "%u", &vrs[i]) != 1) return 0;
    }
    return 1;
}

/* The plan's header, up to and including "steps K H"; the input rows follow in f. */
static void read_plan(FILE *f, plan *p)
{
    char key[32];
    memset(p, 0, sizeof(*p));
    while (fscanf(f, "%31s", key) == 1) {
        if (strcmp(key, "binary") == 0 || strcmp(key, "token") == 0
            || strcmp(key, "resources") == 0) {
            char *dst = key[0] == 'b' ? p->binary : key[0] == 't' ? p->token : p->resources;
            if (fscanf(f, " %4095[^\n]", dst) != 1) fail("a path or token is missing");
        } else if (strcmp(key, "inputs") == 0) {
            if (!read_vrs(f, &p->n_in, p->in)) fail("bad inputs line");
        } else if (strcmp(key, "outputs") == 0) {
            if (!read_vrs(f, &p->n_out, p->out)) fail("bad outputs line");
        } else if (strcmp(key, "steps") == 0) {
            if (fscanf(f, "%ld %lf", &p->steps, &p->h) != 2) fail("bad steps line");
            return;
        } else if (strcmp(key, "real") == 0 || strcmp(key, "int") == 0
                   || strcmp(key, "enum") == 0 || strcmp(key, "bool") == 0) {
            param *q = &p->params[p->n_params];
            if (p->n_params >= MAX_VARS) fail("too many parameters");
            q->kind = key[0];
            if (fscanf(f, "%u %lf", &q->vr, &q->value) != 2) fail("bad parameter line");
            p->n_params++;
        } else {
            fail("unknown plan item");
        }
    }
    fail("the plan has no steps line");
}

#define LOAD(type, name) type name = (type)symbol(lib, #name); if (name == NULL) fail(#name)

#if DRIVER_FMI == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

static void run(library lib, const plan *p, FILE *in, FILE *out)
{
    static const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate);
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode);
    LOAD(fmi2SetRealTYPE *, fmi2SetReal);
    LOAD(fmi2GetRealTYPE *, fmi2GetReal);
    LOAD(fmi2SetIntegerTYPE *, fmi2SetInteger);
    LOAD(fmi2SetBooleanTYPE *, fmi2SetBoolean);
    LOAD(fmi2DoStepTYPE *, fmi2DoStep);
    LOAD(fmi2TerminateTYPE *, fmi2Terminate);
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance);
    fmi2Real u[MAX_VARS], y[MAX_VARS];
    long k;
    int i;
    fmi2Component c = fmi2Instantiate("driver", fmi2CoSimulation, p->token, p->resources, &cb,
                                      fmi2False, fmi2False);
    if (c == NULL) fail("fmi2Instantiate");
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK
        || fmi2EnterInitializationMode(c) != fmi2OK) {
        fail("initialisation");
    }
    for (i = 0; i < p->n_params; i++) {
        const param *q = &p->params[i];
        fmi2Status s;
        if (q->kind == 'r') {
            s = fmi2SetReal(c, &q->vr, 1, &q->value);
        } else if (q->kind == 'b') {
            fmi2Boolean b = q->value != 0.0;
            s = fmi2SetBoolean(c, &q->vr, 1, &b);
        } else {
            fmi2Integer v = (fmi2Integer)q->value;
            s = fmi2SetInteger(c, &q->vr, 1, &v);
        }
        if (s != fmi2OK) fail("setting a parameter");
    }
    if (fmi2ExitInitializationMode(c) != fmi2OK) fail("fmi2ExitInitializationMode");
    for (k = 0; k <= p->steps; k++) {
        if (fmi2GetReal(c, p->out, (size_t)p->n_out, y) != fmi2OK) fail("fmi2GetReal");
        for (i = 0; i < p->n_out; i++) fprintf(out, i ? " %.17g" : "%.17g", y[i]);
        fputc('\n', out);
        if (k == p->steps) break;
        for (i = 0; i < p->n_in; i++) {
            if (fscanf(in, "%lf", &u[i]) != 1) fail("an input row is short");
        }
        if (fmi2SetReal(c, p->in, (size_t)p->n_in, u) != fmi2OK) fail("fmi2SetReal");
        if (fmi2DoStep(c, (double)k * p->h, p->h, fmi2True) != fmi2OK) fail("fmi2DoStep");
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

static void run(library lib, const plan *p, FILE *in, FILE *out)
{
    LOAD(fmi3InstantiateCoSimulationTYPE *, fmi3InstantiateCoSimulation);
    LOAD(fmi3EnterInitializationModeTYPE *, fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationModeTYPE *, fmi3ExitInitializationMode);
    LOAD(fmi3SetFloat64TYPE *, fmi3SetFloat64);
    LOAD(fmi3GetFloat64TYPE *, fmi3GetFloat64);
    LOAD(fmi3SetInt32TYPE *, fmi3SetInt32);
    LOAD(fmi3SetInt64TYPE *, fmi3SetInt64);
    LOAD(fmi3SetBooleanTYPE *, fmi3SetBoolean);
    LOAD(fmi3DoStepTYPE *, fmi3DoStep);
    LOAD(fmi3TerminateTYPE *, fmi3Terminate);
    LOAD(fmi3FreeInstanceTYPE *, fmi3FreeInstance);
    fmi3Float64 u[MAX_VARS], y[MAX_VARS], last;
    fmi3Boolean event, stop, early;
    long k;
    int i;
    fmi3Instance c = fmi3InstantiateCoSimulation("driver", p->token, p->resources, fmi3False,
                                                 fmi3False, fmi3False, fmi3False, NULL, 0,
                                                 NULL, logger, NULL);
    if (c == NULL) fail("fmi3InstantiateCoSimulation");
    if (fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK) {
        fail("fmi3EnterInitializationMode");
    }
    for (i = 0; i < p->n_params; i++) {
        const param *q = &p->params[i];
        fmi3Status s;
        if (q->kind == 'r') {
            s = fmi3SetFloat64(c, &q->vr, 1, &q->value, 1);
        } else if (q->kind == 'b') {
            fmi3Boolean b = q->value != 0.0;
            s = fmi3SetBoolean(c, &q->vr, 1, &b, 1);
        } else if (q->kind == 'e') {
            fmi3Int64 v = (fmi3Int64)q->value;
            s = fmi3SetInt64(c, &q->vr, 1, &v, 1);
        } else {
            fmi3Int32 v = (fmi3Int32)q->value;
            s = fmi3SetInt32(c, &q->vr, 1, &v, 1);
        }
        if (s != fmi3OK) fail("setting a parameter");
    }
    if (fmi3ExitInitializationMode(c) != fmi3OK) fail("fmi3ExitInitializationMode");
    for (k = 0; k <= p->steps; k++) {
        if (fmi3GetFloat64(c, p->out, (size_t)p->n_out, y, (size_t)p->n_out) != fmi3OK) {
            fail("fmi3GetFloat64");
        }
        for (i = 0; i < p->n_out; i++) fprintf(out, i ? " %.17g" : "%.17g", y[i]);
        fputc('\n', out);
        if (k == p->steps) break;
        for (i = 0; i < p->n_in; i++) {
            if (fscanf(in, "%lf", &u[i]) != 1) fail("an input row is short");
        }
        if (fmi3SetFloat64(c, p->in, (size_t)p->n_in, u, (size_t)p->n_in) != fmi3OK) {
            fail("fmi3SetFloat64");
        }
        if (fmi3DoStep(c, (double)k * p->h, p->h, fmi3True, &event, &stop, &early, &last)
            != fmi3OK) {
            fail("fmi3DoStep");
        }
    }
    fmi3Terminate(c);
    fmi3FreeInstance(c);
}
#endif

int main(int argc, char **argv)
{
    plan p;
    FILE *in, *out;
    library lib;
    if (argc != 3) {
        fprintf(stderr, "usage: load_driver PLAN OUT\n");
        return 2;
    }
    in = fopen(argv[1], "r");
    if (in == NULL) fail("cannot open the plan");
    read_plan(in, &p);
    lib = open_library(p.binary);
    if (lib == NULL) fail("cannot load the binary");
    out = fopen(argv[2], "w");
    if (out == NULL) fail("cannot write the output file");
    run(lib, &p, in, out);
    fclose(out);
    fclose(in);
    return 0;
}
