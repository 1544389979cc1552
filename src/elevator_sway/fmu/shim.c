/* elevator-sway FMU shim: a thin FMI 2.0 co-simulation library in front of pythonfmu's binary.
 *
 * Built by elevator_sway.fmu.shim for each FMU with
 *   -DLIBPYTHON="<libpython of the build machine>" -DREAL_NAME="<id>.pythonfmu.so" -DFAILED_VR=<vr of fmu.failed>
 * It does three things, and otherwise forwards every call unchanged:
 *  1. In a host without Python (a C/C++ master such as Ecos), it loads libpython with RTLD_GLOBAL before
 *     pythonfmu's library, which expects the Python C API in the global symbol scope. ELEVATOR_SWAY_LIBPYTHON
 *     overrides the library path. Such a host exits through _exit() after its own exit handlers, because the
 *     interpreter's finalisation (pythonfmu calls Py_FinalizeEx at exit) can crash in compiled extensions.
 *  2. Errors: the Python side never raises into the host; it marks the instance failed (Boolean fmu.failed)
 *     and logs why. After every setter, initialisation call and doStep the shim reads that flag and returns
 *     fmi2Error while it is set (pythonfmu alone would report OK or fmi2Discard).
 *  3. Nothing else: capability flags and variables are those of modelDescription.xml.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "fmi2Functions.h"

static void* real = NULL;

static void exit_now(int status, void* arg) { (void)arg; fflush(NULL); _exit(status); }

static void* load_real(void)
{
    if (real) return real;
    int own_python = 0;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) { /* no Python in this process yet */
        const char* candidates[] = {getenv("ELEVATOR_SWAY_LIBPYTHON"), LIBPYTHON};
        for (int i = 0; i < 2; ++i)
            if (candidates[i] && *candidates[i] && dlopen(candidates[i], RTLD_NOW | RTLD_GLOBAL)) { own_python = 1; break; }
    }
    Dl_info info;
    if (!dladdr((void*)&load_real, &info) || !info.dli_fname) return NULL;
    char path[4096];
    strncpy(path, info.dli_fname, sizeof path - 1);
    path[sizeof path - 1] = 0;
    char* slash = strrchr(path, '/');
    if (!slash) return NULL;
    snprintf(slash + 1, sizeof path - (size_t)(slash + 1 - path), "%s", REAL_NAME);
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real) fprintf(stderr, "[elevator-sway shim] %s\n", dlerror());
    else if (own_python) {
        dlopen(info.dli_fname, RTLD_NOW | RTLD_NODELETE); /* stay loaded until exit_now runs */
        on_exit(exit_now, NULL);
    }
    return real;
}

static void* sym(const char* name) { void* h = load_real(); return h ? dlsym(h, name) : NULL; }

static fmi2Status failed_check(fmi2Component c, fmi2Status s)
{
    static fmi2GetBooleanTYPE* get = NULL;
    if (s == fmi2Fatal || c == NULL) return s;
    if (!get) get = (fmi2GetBooleanTYPE*)sym("fmi2GetBoolean");
    if (!get) return fmi2Error;
    fmi2ValueReference vr = FAILED_VR;
    fmi2Boolean failed = fmi2False;
    if (get(c, &vr, 1, &failed) > fmi2Warning) return fmi2Error;
    return failed ? fmi2Error : s;
}

#define FWD(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; \
        if (!f) f = (NAME##TYPE*)sym(#NAME); return f ? f ARGS : fmi2Error; }
#define CHECKED(NAME, PARAMS, ARGS) \
    FMI2_Export fmi2Status NAME PARAMS { static NAME##TYPE* f = NULL; \
        if (!f) f = (NAME##TYPE*)sym(#NAME); return f ? failed_check(c, f ARGS) : fmi2Error; }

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
    return f(name, type, guid, resources, cb, visible, logging);
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    fmi2FreeInstanceTYPE* f = (fmi2FreeInstanceTYPE*)sym("fmi2FreeInstance");
    if (f) f(c);
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    static fmi2DoStepTYPE* f = NULL;
    if (!f) f = (fmi2DoStepTYPE*)sym("fmi2DoStep");
    if (!f) return fmi2Error;
    fmi2Status s = f(c, t, h, no_prior);
    if (s == fmi2Discard) s = fmi2Error; /* do_step returns False only when the instance failed */
    return failed_check(c, s);
}

FWD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]), (c, on, n, cats))
CHECKED(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_def,
                              fmi2Real t1), (c, tol_def, tol, t0, stop_def, t1))
CHECKED(fmi2EnterInitializationMode, (fmi2Component c), (c))
CHECKED(fmi2ExitInitializationMode, (fmi2Component c), (c))
FWD(fmi2Terminate, (fmi2Component c), (c))
FWD(fmi2Reset, (fmi2Component c), (c))
FWD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FWD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FWD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FWD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
CHECKED(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
CHECKED(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (c, vr, n, v))
CHECKED(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (c, vr, n, v))
CHECKED(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), (c, vr, n, v))
FWD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate* s), (c, s))
CHECKED(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
FWD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate* s), (c, s))
FWD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t* n), (c, s, n))
FWD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n))
FWD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s), (c, b, n, s))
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
