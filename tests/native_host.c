/* A co-simulation master in plain C for the native FMUs (tests/test_native_fmu.py): no Python anywhere.
 *
 *   native_host PLAN
 *
 * PLAN (text, whitespace-separated), written by the test from the FMUs' modelDescriptions:
 *   for the building, the drive, the elevator: <binary .so> <resources folder URI> <GUID>
 *   <steps> <h>
 *   <drive's "parked" value reference> <0|1>
 *   5 pairs <source vr> <elevator input vr>: building y_roof, v_roof, then drive l, v, a
 *   <n> then n elevator output value references
 * Initialises building and drive, starts the elevator at their outputs, takes Jacobi steps (every FMU from t
 * with the others' outputs at t, as elevator_sway.fmu.master) and prints, per step, t, the elevator's outputs and
 * the 5 outputs of building and drive it takes as inputs, with all digits. First line: "libpython <0|1>"
 * (whether any libpython is mapped into this process).
 *
 * The same source builds a Windows master (x86_64-w64-mingw32-gcc, run under wine64 by the tests): the binaries
 * are then .dll paths, loaded with LoadLibrary, and the Python check looks at the process's modules.
 */
#include <string.h>
#include "native_host_common.h"
#ifdef _WIN32
#include <psapi.h>
#endif

#ifdef _WIN32
/* whether a module named python* (python3.dll, python311.dll ...) is loaded into this process */
static int python_loaded(void)
{
    HMODULE mods[1024];
    DWORD bytes = 0;
    if (!EnumProcessModules(GetCurrentProcess(), mods, sizeof mods, &bytes)) return -1;
    for (DWORD i = 0; i < bytes / sizeof(HMODULE); ++i) {
        char name[MAX_PATH];
        if (!GetModuleBaseNameA(GetCurrentProcess(), mods[i], name, sizeof name)) continue;
        for (char *q = name; *q; ++q) if (*q >= 'A' && *q <= 'Z') *q += 32;
        if (strstr(name, "python")) return 1;
    }
    return 0;
}
#else
static int python_loaded(void)
{
    int has_python = 0;
    FILE *maps = fopen("/proc/self/maps", "r");
    char line[8192];
    while (maps && fgets(line, sizeof line, maps))
        if (strstr(line, "libpython")) has_python = 1;
    if (maps) fclose(maps);
    return maps ? has_python : -1;
}
#endif

#define CHECK(x) do { if ((x) > fmi2Warning) { fprintf(stderr, "failed: %s\n", #x); return 5; } } while (0)

int main(int argc, char **argv)
{
    if (argc != 2) { fprintf(stderr, "usage: native_host PLAN\n"); return 2; }
    FILE *plan = fopen(argv[1], "r");
    if (!plan) return 2;
    char so[3][4096], res[3][4096], guid[3][128];
    for (int i = 0; i < 3; ++i)
        if (fscanf(plan, "%4095s %4095s %127s", so[i], res[i], guid[i]) != 3) return 2;
    long steps;
    double h;
    unsigned parked_vr, src[5], dst[5], out[256];
    int parked, n_out;
    if (fscanf(plan, "%ld %lf %u %d", &steps, &h, &parked_vr, &parked) != 4) return 2;
    for (int i = 0; i < 5; ++i)
        if (fscanf(plan, "%u %u", &src[i], &dst[i]) != 2) return 2;
    if (fscanf(plan, "%d", &n_out) != 1 || n_out > 256) return 2;
    for (int i = 0; i < n_out; ++i)
        if (fscanf(plan, "%u", &out[i]) != 1) return 2;
    fclose(plan);

    fmu_t b, d, e;
    load(&b, so[0], res[0], guid[0], "building");
    load(&d, so[1], res[1], guid[1], "drive");
    load(&e, so[2], res[2], guid[2], "elevator");
    fmi2Boolean pk = parked ? fmi2True : fmi2False;
    CHECK(d.set_boolean(d.c, &parked_vr, 1, &pk));
    CHECK(b.enter(b.c)); CHECK(b.exit_init(b.c));
    CHECK(d.enter(d.c)); CHECK(d.exit_init(d.c));
    double u[5], y[256];
    CHECK(b.get_real(b.c, src, 2, u));
    CHECK(d.get_real(d.c, src + 2, 3, u + 2));
    CHECK(e.set_real(e.c, dst, 5, u));
    CHECK(e.enter(e.c)); CHECK(e.exit_init(e.c));

    printf("libpython %d\n", python_loaded());

    for (long k = 0; k < steps; ++k) {
        double t = k * h;
        CHECK(e.set_real(e.c, dst, 5, u));
        CHECK(b.do_step(b.c, t, h, fmi2True));
        CHECK(d.do_step(d.c, t, h, fmi2True));
        CHECK(e.do_step(e.c, t, h, fmi2True));
        CHECK(e.get_real(e.c, out, (size_t)n_out, y));
        CHECK(b.get_real(b.c, src, 2, u));
        CHECK(d.get_real(d.c, src + 2, 3, u + 2));
        printf("%.17g", (k + 1) * h);
        for (int i = 0; i < n_out; ++i) printf(" %.17g", y[i]);
        for (int i = 0; i < 5; ++i) printf(" %.17g", u[i]); /* the building's and the drive's outputs at t + h */
        printf("\n");
    }
    e.free_instance(e.c); d.free_instance(d.c); b.free_instance(b.c);
    return 0;
}
