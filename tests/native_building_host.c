/* A plain C master for the native BuildingSway alone (tests/test_native_fmu.py), on Linux and, built with
 * mingw-w64, under wine64: the modal building (excitation 2) with its tunable parameters set between
 * communication points, as tests/test_native_fmu.py's _building_steps does, with inputs computed exactly
 * (integer arithmetic and one division, no libm: the same doubles on every platform).
 *
 *   native_building_host PLAN
 *
 * PLAN: <binary> <resources folder URI> <GUID>, then the value references of excitation, T1, A_roof, t_start,
 * zeta, participation, modal_mass, ground.a, wind.F, y_roof, v_roof, a_roof. Prints per step t and the three
 * outputs with all digits.
 */
#include "native_host_common.h"

/* the inputs at step k: exact (integers, one division) */
static double ground_a(long k) { return 1.5 * (double)((k * 37) % 200 - 100) / 100.0; }
static double wind_f(long k) { return 2e5 * (double)((k * 11) % 90 - 45) / 45.0; }

#define CHECK(x) do { if ((x) > fmi2Warning) { fprintf(stderr, "failed: %s\n", #x); return 5; } } while (0)

int main(int argc, char **argv)
{
    if (argc != 2) { fprintf(stderr, "usage: native_building_host PLAN\n"); return 2; }
    FILE *plan = fopen(argv[1], "r");
    char lib_path[4096], res[4096], guid[128];
    unsigned vr[12];
    if (!plan || fscanf(plan, "%4095s %4095s %127s", lib_path, res, guid) != 3) return 2;
    for (int i = 0; i < 12; ++i)
        if (fscanf(plan, "%u", &vr[i]) != 1) return 2;
    fclose(plan);
    enum { EXC, T1, A_ROOF, T_START, ZETA, PART, MASS, GA, WIND, Y };
    fmu_t f;
    load(&f, lib_path, res, guid, "building");
    fmi2Component c = f.c;
    fmi2Integer modal = 2;
    double start[2] = {3.0, 0.25};
    unsigned start_vr[2] = {vr[T1], vr[T_START]};
    CHECK(f.set_integer(c, &vr[EXC], 1, &modal));
    CHECK(f.set_real(c, start_vr, 2, start));
    CHECK(f.enter(c)); CHECK(f.exit_init(c));
    /* the sets of _BUILDING_SETS */
    unsigned s500[2] = {vr[T1], vr[A_ROOF]}, s1200[2] = {vr[T_START], vr[ZETA]}, s1900[3] = {vr[PART], vr[MASS], vr[T1]};
    double v500[2] = {2.2, 0.3}, v1200[2] = {15.0, 0.1}, v1900[3] = {1.2, 5e6, 5.5}, v2500 = 5.5;
    double t = 0.0, y[3];
    for (long k = 0; k < 3000; ++k) {
        double h = k < 2000 ? 0.01 : 0.005;
        if (k == 500) CHECK(f.set_real(c, s500, 2, v500));
        if (k == 1200) CHECK(f.set_real(c, s1200, 2, v1200));
        if (k == 1900) CHECK(f.set_real(c, s1900, 3, v1900));
        if (k == 2500) CHECK(f.set_real(c, &vr[T1], 1, &v2500));
        double u[2] = {ground_a(k), wind_f(k)};
        unsigned uvr[2] = {vr[GA], vr[WIND]};
        CHECK(f.set_real(c, uvr, 2, u));
        CHECK(f.do_step(c, t, h, fmi2True));
        CHECK(f.get_real(c, &vr[Y], 3, y));
        t += h;
        printf("%.17g %.17g %.17g %.17g\n", t, y[0], y[1], y[2]);
    }
    f.free_instance(c);
    return 0;
}
