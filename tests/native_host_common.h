/* What the plain C test masters tests/native_host.c, native_building_host.c and native_drive_host.c share:
 * loading an FMU's binary (dlopen on Linux; LoadLibrary on Windows, built with mingw-w64), a symbol that must
 * exist, the logger that prints every message to stderr, and one co-simulation instance with the FMI functions
 * the masters call (fmu_t, load). Included from the masters' own folder by both compilers. */
#ifndef NATIVE_HOST_COMMON_H
#define NATIVE_HOST_COMMON_H
#include <stdio.h>
#include <stdlib.h>
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif
#include "fmi2Functions.h"

#ifdef _WIN32
static inline void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static inline void *symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static inline const char *load_error(void) { static char b[64]; snprintf(b, sizeof b, "LoadLibrary error %lu", GetLastError()); return b; }
#else
static inline void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static inline void *symbol(void *lib, const char *name) { return dlsym(lib, name); }
static inline const char *load_error(void) { return dlerror(); }
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}

/* the function `name` of the binary `lib`; exit code 3 if it has none */
static inline void *need(void *lib, const char *name)
{
    void *f = symbol(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(3); }
    return f;
}

/* one co-simulation instance of a binary, with the FMI 2.0 functions the masters call */
typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2Component c;
} fmu_t;

/* load the binary `so`, instantiate `name` (co-simulation, the resources folder URI, the GUID) and set up the
 * experiment from t = 0; exit code 3 if the binary or one of the functions is missing, 4 if instantiation or the
 * setup fails */
static inline void load(fmu_t *f, const char *so, const char *resources, const char *guid, const char *name)
{
    static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    f->lib = open_library(so);
    if (!f->lib) { fprintf(stderr, "%s: %s\n", so, load_error()); exit(3); }
    f->instantiate = need(f->lib, "fmi2Instantiate");
    f->setup = need(f->lib, "fmi2SetupExperiment");
    f->enter = need(f->lib, "fmi2EnterInitializationMode");
    f->exit_init = need(f->lib, "fmi2ExitInitializationMode");
    f->set_real = need(f->lib, "fmi2SetReal");
    f->set_integer = need(f->lib, "fmi2SetInteger");
    f->set_boolean = need(f->lib, "fmi2SetBoolean");
    f->get_real = need(f->lib, "fmi2GetReal");
    f->do_step = need(f->lib, "fmi2DoStep");
    f->free_instance = need(f->lib, "fmi2FreeInstance");
    f->c = f->instantiate(name, fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2False);
    if (!f->c) { fprintf(stderr, "%s: instantiate failed\n", name); exit(4); }
    if (f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) exit(4);
}
#endif
