/* elevator-sway FMU shim: a thin FMI 2.0 co-simulation library in front of pythonfmu's binary.
 *
 * Built by elevator_sway.fmu.shim for each FMU with
 *   -DLIBPYTHON="<libpython of the build machine>" -DREAL_NAME="<id>.pythonfmu.so" -DFAILED_VR=<vr of fmu.failed>
 *   -DNOFINALIZE_NAME="<id>.nofinalize.so"
 * It does four things, and otherwise forwards every call unchanged:
 *  1. In a host without Python (a C/C++ master such as Ecos), it loads libpython with RTLD_GLOBAL before
 *     pythonfmu's library, which expects the Python C API in the global symbol scope. ELEVATOR_SWAY_LIBPYTHON
 *     overrides the library path. Before libpython it loads <id>.nofinalize.so (a no-op Py_FinalizeEx and
 *     Py_Finalize) with RTLD_GLOBAL: pythonfmu finalises the interpreter at exit, which can crash in compiled
 *     extensions, so the interpreter is left to the process's end and every host exit handler runs.
 *  2. Errors: the Python side never raises into the host; it marks the instance failed (Boolean fmu.failed)
 *     and logs why. After every setter, initialisation call, state restore and doStep taken in Python the shim
 *     reads that flag and returns fmi2Error while it is set (pythonfmu alone would report OK or fmi2Discard).
 *  3. The fast path (elevator_sway.fmu.fastpath): the Python slave publishes a compiled step function, its
 *     table of arrays and the addresses of its bound Real variables. While published and not failed, fmi2DoStep
 *     calls that function directly and fmi2GetReal / fmi2SetReal of those variables read and write them (with
 *     the variables' ranges checked); the Real parameters, Integers and Booleans it publishes are read there too
 *     (set in Python only); a step the function declines, a value out of range and every other call
 *     go to Python, which names what is wrong. The shim withdraws the fast path before every call that may
 *     rebuild the Python side (initialisation, reset, state restore, a step taken in Python, a setter taken
 *     in Python: a tunable parameter is applied by the next step, which then runs in Python).
 *  4. Nothing else: capability flags and variables are those of modelDescription.xml.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void* real = NULL;

/* The path of a library beside this one. */
static int sibling(const char* name, char* path, size_t size)
{
    Dl_info info;
    if (!dladdr((void*)&sibling, &info) || !info.dli_fname) return 0;
    strncpy(path, info.dli_fname, size - 1);
    path[size - 1] = 0;
    char* slash = strrchr(path, '/');
    if (!slash) return 0;
    snprintf(slash + 1, size - (size_t)(slash + 1 - path), "%s", name);
    return 1;
}

static void* load_real(void)
{
    if (real) return real;
    char path[4096];
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) { /* no Python in this process yet: a C/C++ host */
        /* pythonfmu finalises the interpreter it started when the process exits, and that crashes in compiled
         * extensions (scipy): a no-op Py_FinalizeEx, first in the global scope, keeps it alive to the end */
        if (sibling(NOFINALIZE_NAME, path, sizeof path) && !dlopen(path, RTLD_NOW | RTLD_GLOBAL))
            fprintf(stderr, "[elevator-sway shim] %s\n", dlerror());
        const char* candidates[] = {getenv("ELEVATOR_SWAY_LIBPYTHON"), LIBPYTHON};
        for (int i = 0; i < 2; ++i)
            if (candidates[i] && *candidates[i] && dlopen(candidates[i], RTLD_NOW | RTLD_GLOBAL)) break;
    }
    if (!sibling(REAL_NAME, path, sizeof path)) return NULL;
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real) fprintf(stderr, "[elevator-sway shim] %s\n", dlerror());
    return real;
}

static void* sym(const char* name) { void* h = load_real(); return h ? dlsym(h, name) : NULL; }

/* ---- instances and the fast path ------------------------------------------------------------------------ */
#define ES_MAX_VARS 256
#define ES_MAX_VR 8192
#define ES_DONE 1
#define ES_PLANNED 5 /* advanced after acting on an input (fastpath.PLANNED): as good as ES_DONE */
enum { ES_SETTABLE = 1, ES_HAS_LO = 2, ES_LO_OPEN = 4, ES_HAS_HI = 8, ES_HI_OPEN = 16 };
typedef int32_t (*es_step_fn)(int64_t* table, double t, double h);
typedef struct { double* ptr; double lo, hi; int flags; } es_var;
typedef struct {
    fmi2Component real;  /* pythonfmu's instance */
    int failed;          /* fmu.failed as last read */
    int armed;           /* fast path published and valid */
    es_step_fn step;
    int64_t* table;
    double* time;
    int stop_defined;    /* fmi2SetupExperiment's stop time: no step may end beyond it (FMI 2.0) */
    double stop;
    int nvars;
    es_var vars[ES_MAX_VARS];
    int16_t slot[ES_MAX_VR]; /* value reference -> index into vars, -1 = not published */
    int32_t* ints[ES_MAX_VARS]; /* Integer and Boolean variables, read only (Python keeps them current) */
    int16_t islot[ES_MAX_VR]; /* value reference -> index into ints, -1 = not published */
} Inst;

static __thread Inst* es_claimable = NULL; /* the instance pythonfmu is constructing in this thread */

/* Called by the Python slave while it is constructed (inside fmi2Instantiate or fmi2Reset). */
FMI2_Export void* elevator_sway_shim_claim(void) { return es_claimable; }

FMI2_Export int elevator_sway_shim_publish(void* handle, void* step, int64_t* table, double* time, int n,
                                           const unsigned int* vrs, const int64_t* addrs, const double* lo,
                                           const double* hi, const int* flags)
{
    Inst* in = (Inst*)handle;
    in->armed = 0;
    if (!step || !table || !time || n < 0 || n > ES_MAX_VARS) return 0;
    for (int i = 0; i < n; ++i)
        if (vrs[i] >= ES_MAX_VR) return 0;
    memset(in->slot, 0xff, sizeof in->slot);
    memset(in->islot, 0xff, sizeof in->islot);
    for (int i = 0; i < n; ++i) {
        in->vars[i].ptr = (double*)(intptr_t)addrs[i];
        in->vars[i].lo = lo[i];
        in->vars[i].hi = hi[i];
        in->vars[i].flags = flags[i];
        in->slot[vrs[i]] = (int16_t)i;
    }
    in->nvars = n;
    in->step = (es_step_fn)step;
    in->table = table;
    in->time = time;
    in->armed = 1;
    return 1;
}

/* After elevator_sway_shim_publish: the Integer and Boolean variables fmi2GetInteger/fmi2GetBoolean may read. */
FMI2_Export int elevator_sway_shim_publish_integers(void* handle, int n, const unsigned int* vrs, const int64_t* addrs)
{
    Inst* in = (Inst*)handle;
    if (n < 0 || n > ES_MAX_VARS) return 0;
    for (int i = 0; i < n; ++i)
        if (vrs[i] >= ES_MAX_VR) return 0;
    for (int i = 0; i < n; ++i) {
        in->ints[i] = (int32_t*)(intptr_t)addrs[i];
        in->islot[vrs[i]] = (int16_t)i;
    }
    return 1;
}

/* Called by the Python slave before it replaces or frees the arrays it published, and when it fails. */
FMI2_Export void elevator_sway_shim_withdraw(void* handle) { if (handle) ((Inst*)handle)->armed = 0; }

static int es_value_ok(const es_var* v, double x)
{
    if (!isfinite(x)) return 0;
    if (v->flags & ES_HAS_LO) { if ((v->flags & ES_LO_OPEN) ? !(x > v->lo) : !(x >= v->lo)) return 0; }
    if (v->flags & ES_HAS_HI) { if ((v->flags & ES_HI_OPEN) ? !(x < v->hi) : !(x <= v->hi)) return 0; }
    return 1;
}

static fmi2Status failed_check(fmi2Component c, fmi2Status s)
{
    static fmi2GetBooleanTYPE* get = NULL;
    if (s == fmi2Fatal || c == NULL) return s;
    Inst* in = (Inst*)c;
    if (!get) get = (fmi2GetBooleanTYPE*)sym("fmi2GetBoolean");
    if (!get) return fmi2Error;
    fmi2ValueReference vr = FAILED_VR;
    fmi2Boolean failed = fmi2False;
    if (get(in->real, &vr, 1, &failed) > fmi2Warning) { in->failed = 1; return fmi2Error; }
    in->failed = failed ? 1 : 0;
    return failed ? fmi2Error : s;
}

/* A call that only reads (getters, state copies): fmi2Error if this call made the instance fail; reading an
 * instance that failed before stays possible (FMI 2.0 allows getters in the error state). */
static fmi2Status read_check(fmi2Component c, fmi2Status s, int failed_before)
{
    fmi2Status r = failed_check(c, s);
    return (r == fmi2Error && failed_before && s <= fmi2Warning) ? s : r;
}

/* FWD: forward as is. CHECKED: forward, then report fmi2Error while fmu.failed is set. REBUILDS: as CHECKED, with
 * the fast path withdrawn first (the Python side re-publishes it when its arrays are ready). */
#define FWD(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; if (!c) return fmi2Error; \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        Inst* in_ = (Inst*)c; { fmi2Component c = in_->real; return f ARGS; } }
#define CHECKED(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; if (!c) return fmi2Error; \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        Inst* in_ = (Inst*)c; fmi2Status s_; { fmi2Component c = in_->real; s_ = f ARGS; } \
        return failed_check((fmi2Component)in_, s_); }
#define READS(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; if (!c) return fmi2Error; \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        Inst* in_ = (Inst*)c; int before_ = in_->failed; fmi2Status s_; \
        { fmi2Component c = in_->real; s_ = f ARGS; } \
        return read_check((fmi2Component)in_, s_, before_); }
#define REBUILDS(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; if (!c) return fmi2Error; \
        ((Inst*)c)->armed = 0; \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        Inst* in_ = (Inst*)c; fmi2Status s_; { fmi2Component c = in_->real; s_ = f ARGS; } \
        return failed_check((fmi2Component)in_, s_); }

FMI2_Export const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char* fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions* cb, fmi2Boolean visible, fmi2Boolean logging)
{
    fmi2InstantiateTYPE* f = (fmi2InstantiateTYPE*)sym("fmi2Instantiate");
    if (!f) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Fatal, "logStatusFatal",
                       "cannot load the pythonfmu library or libpython (set ELEVATOR_SWAY_LIBPYTHON)");
        return NULL;
    }
    Inst* in = (Inst*)calloc(1, sizeof(Inst));
    if (!in) return NULL;
    es_claimable = in;
    in->real = f(name, type, guid, resources, cb, visible, logging);
    es_claimable = NULL;
    if (!in->real) { free(in); return NULL; }
    return (fmi2Component)in;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    fmi2FreeInstanceTYPE* f = (fmi2FreeInstanceTYPE*)sym("fmi2FreeInstance");
    if (!c) return;
    Inst* in = (Inst*)c;
    in->armed = 0;
    if (f) f(in->real);
    free(in);
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    static fmi2ResetTYPE* f = NULL;
    if (!c) return fmi2Error;
    Inst* in = (Inst*)c;
    in->armed = 0;
    in->stop_defined = 0;
    if (!f) f = (fmi2ResetTYPE*)sym("fmi2Reset");
    if (!f) return fmi2Error;
    es_claimable = in; /* pythonfmu constructs a new Python object */
    fmi2Status s = f(in->real);
    es_claimable = NULL;
    return failed_check(c, s);
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    static fmi2DoStepTYPE* f = NULL;
    if (!c) return fmi2Error;
    Inst* in = (Inst*)c;
    /* a step past the stop time goes to Python, which refuses it with a message */
    double scale = in->stop > 1.0 ? in->stop : in->stop < -1.0 ? -in->stop : 1.0; /* (no libm in C hosts) */
    int past_stop = in->stop_defined && t + h > in->stop + 1e-9 * scale;
    int rc = in->armed && !in->failed && !past_stop ? in->step(in->table, t, h) : 0;
    if (rc == ES_DONE || rc == ES_PLANNED) {
        *in->time = t + h;
        return fmi2OK;
    }
    in->armed = 0;
    if (!f) f = (fmi2DoStepTYPE*)sym("fmi2DoStep");
    if (!f) return fmi2Error;
    fmi2Status s = f(in->real, t, h, no_prior);
    if (s == fmi2Discard) s = fmi2Error; /* do_step returns False only when the instance failed */
    return failed_check(c, s);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    static fmi2GetRealTYPE* f = NULL;
    if (!c) return fmi2Error;
    Inst* in = (Inst*)c;
    if (in->armed) {
        size_t i = 0;
        for (; i < n; ++i) {
            int k = vr[i] < ES_MAX_VR ? in->slot[vr[i]] : -1;
            if (k < 0) break;
            v[i] = *in->vars[k].ptr;
        }
        if (i == n) return fmi2OK;
    }
    if (!f) f = (fmi2GetRealTYPE*)sym("fmi2GetReal");
    if (!f) return fmi2Error;
    int before = in->failed;
    return read_check(c, f(in->real, vr, n, v), before);
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    static fmi2SetRealTYPE* f = NULL;
    if (!c) return fmi2Error;
    Inst* in = (Inst*)c;
    if (in->armed && !in->failed) {
        size_t i = 0;
        for (; i < n; ++i) {
            int k = vr[i] < ES_MAX_VR ? in->slot[vr[i]] : -1;
            if (k < 0 || !(in->vars[k].flags & ES_SETTABLE) || !es_value_ok(&in->vars[k], v[i])) break;
        }
        if (i == n) {
            for (i = 0; i < n; ++i) *in->vars[in->slot[vr[i]]].ptr = v[i];
            return fmi2OK;
        }
    }
    in->armed = 0; /* a parameter (tunable: applied by the next step, in Python) or a refused value */
    if (!f) f = (fmi2SetRealTYPE*)sym("fmi2SetReal");
    return f ? failed_check(c, f(in->real, vr, n, v)) : fmi2Error;
}

FWD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]), (c, on, n, cats))
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real t0,
                                           fmi2Boolean stop_def, fmi2Real t1)
{
    static fmi2SetupExperimentTYPE* f = NULL;
    if (!c) return fmi2Error;
    Inst* in = (Inst*)c;
    in->armed = 0;
    in->stop_defined = stop_def ? 1 : 0;
    in->stop = t1;
    if (!f) f = (fmi2SetupExperimentTYPE*)sym("fmi2SetupExperiment");
    if (!f) return fmi2Error;
    return failed_check(c, f(in->real, tol_def, tol, t0, stop_def, t1));
}
REBUILDS(fmi2EnterInitializationMode, (fmi2Component c), (c))
REBUILDS(fmi2ExitInitializationMode, (fmi2Component c), (c))
FWD(fmi2Terminate, (fmi2Component c), (c))
/* The typed getters and setters with no variables do nothing: a master may call them every step with n = 0, which
 * in Python costs a round trip, and a setter would withdraw the fast path. */
#define READS_N(NAME, T, FAST_PATH) \
    FMI2_Export fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
        static NAME##TYPE* f = NULL; if (!c) return fmi2Error; if (n == 0) return fmi2OK; \
        Inst* in_ = (Inst*)c; \
        FAST_PATH \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        int before_ = in_->failed; \
        return read_check(c, f(in_->real, vr, n, v), before_); }
/* an Integer or Boolean read served from the published int32 values, when every one asked for is published */
#define INTS_FAST \
    if (in_->armed) { \
        size_t i = 0; \
        for (; i < n; ++i) { int k = vr[i] < ES_MAX_VR ? in_->islot[vr[i]] : -1; if (k < 0) break; } \
        if (i == n) { for (i = 0; i < n; ++i) v[i] = *in_->ints[in_->islot[vr[i]]]; return fmi2OK; } \
    }
#define REBUILDS_N(NAME, T) \
    FMI2_Export fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        static NAME##TYPE* f = NULL; if (!c) return fmi2Error; if (n == 0) return fmi2OK; \
        ((Inst*)c)->armed = 0; \
        if (!f) { f = (NAME##TYPE*)sym(#NAME); } if (!f) return fmi2Error; \
        return failed_check(c, f(((Inst*)c)->real, vr, n, v)); }
READS_N(fmi2GetInteger, fmi2Integer, INTS_FAST)
READS_N(fmi2GetBoolean, fmi2Boolean, INTS_FAST)
READS_N(fmi2GetString, fmi2String, )
REBUILDS_N(fmi2SetInteger, fmi2Integer)
REBUILDS_N(fmi2SetBoolean, fmi2Boolean)
REBUILDS_N(fmi2SetString, fmi2String)
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    static fmi2GetFMUstateTYPE* f = NULL;
    static fmi2FreeFMUstateTYPE* release = NULL;
    if (!c || !state) return fmi2Error;
    Inst* in = (Inst*)c;
    if (!f) f = (fmi2GetFMUstateTYPE*)sym("fmi2GetFMUstate");
    if (!release) release = (fmi2FreeFMUstateTYPE*)sym("fmi2FreeFMUstate");
    if (!f) return fmi2Error;
    int before = in->failed;
    fmi2Status s = read_check(c, f(in->real, state), before);
    if (s > fmi2Warning && *state && release) { /* the host frees no state it was refused */
        release(in->real, state);
        *state = NULL;
    }
    return s;
}
REBUILDS(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
FWD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate* s), (c, s))
READS(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t* n), (c, s, n))
READS(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n))
READS(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s), (c, b, n, s))
FWD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                   const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real df[]),
    (c, u, nu, z, nz, dv, df))
FWD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                  const fmi2Real v[]), (c, vr, n, o, v))
FWD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                   fmi2Real v[]), (c, vr, n, o, v))
FWD(fmi2CancelStep, (fmi2Component c), (c))
FWD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status* v), (c, k, v))
FWD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real* v), (c, k, v))
FWD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer* v), (c, k, v))
FWD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v), (c, k, v))
FWD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String* v), (c, k, v))
