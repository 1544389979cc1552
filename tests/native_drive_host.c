/* A plain C master for the native ElevatorDrive alone (tests/test_native_drive.py), on Linux and, built with
 * mingw-w64, under wine64: a run set before initialisation and a scripted command.l, the doubles passed as their
 * IEEE bit patterns (decimal integers), so that both platforms read the same values.
 *
 *   native_drive_host PLAN
 *
 * PLAN: <binary> <resources folder URI> <GUID>
 *       <parked vr> <parked 0|1> <direction vr> <direction 1|-1>
 *       <n> then n times <vr> <bits>            (Real parameters)
 *       <command.l vr> <n outputs> <their vrs>
 *       <steps> <h bits>
 *       <n> then n times <step index> <bits>    (command.l set before that step)
 * Prints per step t and the outputs with all digits.
 */
#include <string.h>
#include "native_host_common.h"

static double read_bits(FILE *f)
{
    char text[32];
    if (fscanf(f, "%31s", text) != 1) { fprintf(stderr, "bad plan\n"); exit(2); }
    unsigned long long u = 0;
    for (const char *p = text; *p; ++p) u = 10 * u + (unsigned long long)(*p - '0');
    double x;
    memcpy(&x, &u, 8);
    return x;
}

static unsigned read_uint(FILE *f)
{
    unsigned u;
    if (fscanf(f, "%u", &u) != 1) { fprintf(stderr, "bad plan\n"); exit(2); }
    return u;
}

#define CHECK(x) do { if ((x) > fmi2Warning) { fprintf(stderr, "failed: %s\n", #x); return 5; } } while (0)

int main(int argc, char **argv)
{
    if (argc != 2) { fprintf(stderr, "usage: native_drive_host PLAN\n"); return 2; }
    FILE *plan = fopen(argv[1], "r");
    char lib_path[4096], res[4096], guid[128];
    if (!plan || fscanf(plan, "%4095s %4095s %127s", lib_path, res, guid) != 3) return 2;
    unsigned parked_vr = read_uint(plan), parked = read_uint(plan), direction_vr = read_uint(plan);
    int direction;
    if (fscanf(plan, "%d", &direction) != 1) return 2;
    unsigned n_params = read_uint(plan), param_vr[16];
    double param[16];
    if (n_params > 16) return 2;
    for (unsigned i = 0; i < n_params; ++i) { param_vr[i] = read_uint(plan); param[i] = read_bits(plan); }
    unsigned command_vr = read_uint(plan), n_out = read_uint(plan), out_vr[16];
    if (n_out > 16) return 2;
    for (unsigned i = 0; i < n_out; ++i) out_vr[i] = read_uint(plan);
    long steps = (long)read_uint(plan);
    double h = read_bits(plan);
    unsigned n_commands = read_uint(plan);
    long *at = calloc(n_commands + 1, sizeof *at);
    double *command = calloc(n_commands + 1, sizeof *command);
    for (unsigned i = 0; i < n_commands; ++i) { at[i] = (long)read_uint(plan); command[i] = read_bits(plan); }
    fclose(plan);
    fmu_t f;
    load(&f, lib_path, res, guid, "drive");
    fmi2Component c = f.c;
    fmi2Boolean b = parked ? fmi2True : fmi2False;
    fmi2Integer d = direction;
    CHECK(f.set_boolean(c, &parked_vr, 1, &b));
    CHECK(f.set_integer(c, &direction_vr, 1, &d));
    CHECK(f.set_real(c, param_vr, n_params, param));
    CHECK(f.enter(c)); CHECK(f.exit_init(c));
    double t = 0.0, y[16];
    for (long k = 0; k < steps; ++k) {
        for (unsigned i = 0; i < n_commands; ++i)
            if (at[i] == k) CHECK(f.set_real(c, &command_vr, 1, &command[i]));
        CHECK(f.do_step(c, t, h, fmi2True));
        CHECK(f.get_real(c, out_vr, n_out, y));
        t += h;
        printf("%.17g", t);
        for (unsigned i = 0; i < n_out; ++i) printf(" %.17g", y[i]);
        printf("\n");
    }
    f.free_instance(c);
    free(at); free(command);
    return 0;
}
