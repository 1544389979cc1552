/* What the plain C test masters tests/native_host.c and tests/native_building_host.c share: loading an FMU's
 * binary (dlopen on Linux; LoadLibrary on Windows, built with mingw-w64), a symbol that must exist, and the
 * logger that prints every message to stderr. Included from the masters' own folder by both compilers. */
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
#endif
