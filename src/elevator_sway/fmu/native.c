/* elevator-sway native FMU: the FMI 2.0 co-simulation wrapper around the ahead-of-time compiled kernels.
 *
 * Built by elevator_sway.fmu.native with a generated header (-DES_HEADER="<FMU>.h") that defines MODEL_IDENTIFIER,
 * MODEL_GUID, MODEL_<NAME>, the table entry indices (ES_*) and the VARIABLES table (value reference, type,
 * causality, flags, table entry and index or -1, start, range, name, unit), and linked with the object of the
 * kernels, which exports es_step_<FMU>, es_start_<FMU> (and es_rule_ElevatorRopeCarRail):
 *   int f(int64_t *table, double, double)   -> DONE (1), DECLINED (2), NEED_SETUP (3), DIVERGED (4), PLANNED (5),
 *                                              -1 raised (the drive's start: DONE or the code of what it refused).
 * No physics here: the wrapper loads the frozen arrays of resources/native.bin (size and FNV-1a hash checked),
 * builds the kernels' table of (address, n0, n1) entries over them, keeps the variables, checks ranges,
 * saves and restores the state, and puts every refusal into a logged message with fmi2Error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#ifdef _WIN32 /* mingw-w64: only the fmi2* functions are exported (FMI2_Export is __declspec(dllexport)) */
#define ES_HIDDEN
#else         /* gcc -fvisibility=hidden: the same */
#define ES_HIDDEN __attribute__((visibility("hidden")))
#endif

typedef struct {
    unsigned vr;
    char type;      /* 'R', 'I', 'B' */
    char causality; /* 'p'arameter, 'i'nput, 'o'utput, 'l'ocal */
    int flags;      /* 1 settable, 2 frozen, 4 has min, 8 min open, 16 has max, 32 max open */
    int entry;      /* table entry holding the value, -1: the instance's own values */
    int index;
    double start, lo, hi;
    const char *name, *unit;
} es_variable;

#include ES_HEADER /* the generated header of this FMU */

#define F_SETTABLE 1
#define F_FROZEN 2
#define F_LO 4
#define F_LO_OPEN 8
#define F_HI 16
#define F_HI_OPEN 32
#define F_TUNABLE 64

#define DONE 1
#define DECLINED 2
#define NEED_SETUP 3
#define DIVERGED 4

#define CAT(a, b) a##b
#define XCAT(a, b) CAT(a, b)
#define STR(a) #a
#define XSTR(a) STR(a)
#define NAME XSTR(MODEL_IDENTIFIER)
int XCAT(es_step_, MODEL_IDENTIFIER)(int64_t *table, double a, double b);
int XCAT(es_start_, MODEL_IDENTIFIER)(int64_t *table, double a, double b);
#ifdef MODEL_ELEVATORROPECARRAIL
int es_rule_ElevatorRopeCarRail(int64_t *table, double a, double b);
#endif
#ifdef MODEL_BUILDINGSWAY
int es_setup_BuildingSway(int64_t *table, double h, double unused);  /* the modal propagator for h */
int es_retune_BuildingSway(int64_t *table, double unused_a, double unused_b); /* kernels.building_continue */
#endif

/* numba's reference counting stays in the compiled code (NRT_decref on every array view), but every array the
 * kernels see is a view without a memory owner (meminfo NULL) and the kernels allocate nothing, so its
 * destructor call is never reached; defined here so that the binary needs no numba runtime. */
ES_HIDDEN void NRT_MemInfo_call_dtor(void *meminfo) { (void)meminfo; abort(); }

/* ---- the frozen arrays ---------------------------------------------------------------------------------- */
typedef struct {
    char name[32];
    int32_t kind; /* 0 shared (read only), 1 mutable (part of the state), 2 extra (not a table entry) */
    int32_t dtype;
    int64_t n0, n1;
} es_array_header;

typedef struct {
    char *blob;           /* the resources file's payload */
    int n;                /* arrays */
    es_array_header **hdr;
    double **data;
} es_resources;

enum { ST_INSTANTIATED, ST_INIT, ST_RUNNING, ST_TERMINATED };

typedef struct {
    fmi2CallbackFunctions cb;
    char *instance;
    int logging;
    int state;
    int failed;
    double time;
    double values[N_VARIABLES]; /* parameters and locals (and the start values of bound variables) */
    double starts[N_VARIABLES]; /* the start values: the modelDescription's, or resources/start_values.json's */
    int has_start_values;
    int retune_pending;   /* a tunable parameter changed: applied before the next step (as the pythonfmu FMUs) */
    es_resources res;
    int n_entries;
    int64_t *table;
    char *mutable_block;  /* every mutable array, one after the other: the FMU state */
    size_t mutable_size;
    char *initial_block;  /* the mutable arrays as frozen (for reset) */
} es_instance;

typedef struct {
    double time;
    int state, failed;
    double values[N_VARIABLES];
    char *block;
    size_t size;
} es_state;

static uint64_t fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
    return h;
}

/* x with the fewest digits that read back as x (as Python's repr); 8 rotating buffers for one message */
static const char *num(double x)
{
    static char buffers[8][32];
    static int next = 0;
    char *b = buffers[next++ & 7];
    if (isnan(x)) return "nan";
    if (isinf(x)) return x > 0 ? "inf" : "-inf";
    int digits = 1;
    for (; digits < 17; ++digits) {
        snprintf(b, 32, "%.*g", digits, x);
        if (strtod(b, NULL) == x) break;
    }
    double a = fabs(x);
    if (a >= 1.0 && a < 1e16) { /* all integer digits, no exponent: 1000, not 1e+03 */
        int whole = (int)floor(log10(a)) + 1;
        if (whole > digits) digits = whole;
    }
    snprintf(b, 32, "%.*g", digits, x);
    return b;
}

/* x as Python's repr(float) writes it (the library's messages): the fewest digits that read back as x, in
 * positional notation for 1e-4 <= |x| < 1e16 (with ".0" when whole), else as 1.5e-05, 1e+16; 8 rotating buffers */
__attribute__((unused)) static const char *pyfloat(double x)
{
    static char buffers[8][40];
    static int next = 0;
    char *b = buffers[next++ & 7];
    if (isnan(x)) return "nan";
    if (isinf(x)) return x > 0 ? "inf" : "-inf";
    if (x == 0.0) return signbit(x) ? "-0.0" : "0.0";
    char e[40];
    int p = 1;
    for (; p < 17; ++p) {
        snprintf(e, sizeof e, "%.*e", p - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    snprintf(e, sizeof e, "%.*e", p - 1, x);
    char digits[24];
    int nd = 0, i = x < 0 ? 1 : 0;
    for (; e[i] && e[i] != 'e'; ++i)
        if (e[i] != '.') digits[nd++] = e[i];
    int exponent = 0, negative = e[i + 1] == '-';
    for (int k = i + 2; e[k]; ++k) exponent = 10 * exponent + (e[k] - '0');
    if (negative) exponent = -exponent;
    while (nd > 1 && digits[nd - 1] == '0') --nd;
    digits[nd] = 0;
    char *o = b;
    if (x < 0) *o++ = '-';
    if (exponent >= -4 && exponent < 16) {
        if (exponent < 0) {
            *o++ = '0'; *o++ = '.';
            for (int k = 0; k < -exponent - 1; ++k) *o++ = '0';
            for (int k = 0; k < nd; ++k) *o++ = digits[k];
        } else {
            for (int k = 0; k <= exponent; ++k) *o++ = k < nd ? digits[k] : '0';
            *o++ = '.';
            if (nd > exponent + 1) for (int k = exponent + 1; k < nd; ++k) *o++ = digits[k];
            else *o++ = '0';
        }
        *o = 0;
    } else {
        *o++ = digits[0];
        if (nd > 1) { *o++ = '.'; for (int k = 1; k < nd; ++k) *o++ = digits[k]; }
        int a = exponent < 0 ? -exponent : exponent; /* < 400 */
        *o++ = 'e'; *o++ = exponent < 0 ? '-' : '+';
        if (a >= 100) *o++ = (char)('0' + a / 100);
        *o++ = (char)('0' + a / 10 % 10); *o++ = (char)('0' + a % 10); *o = 0;
    }
    return b;
}

static void logf_(es_instance *c, fmi2Status status, const char *category, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the message itself is the format (hosts such as fmpy cannot read variadic arguments): '%' doubled */
    char fmt_escaped[4200];
    size_t j = 0;
    for (size_t i = 0; msg[i] && j + 2 < sizeof fmt_escaped; ++i) {
        if (msg[i] == '%') fmt_escaped[j++] = '%';
        fmt_escaped[j++] = msg[i];
    }
    fmt_escaped[j] = 0;
    if (c && c->cb.logger && (c->logging || status >= fmi2Error))
        c->cb.logger(c->cb.componentEnvironment, c->instance, status, category, fmt_escaped);
}

static fmi2Status fail(es_instance *c, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->failed = 1;
    logf_(c, fmi2Error, "logStatusError", "%s", msg);
    return fmi2Error;
}

static const es_variable *find_vr(fmi2ValueReference vr)
{
    for (int i = 0; i < N_VARIABLES; ++i)
        if (VARIABLES[i].vr == vr) return &VARIABLES[i];
    return NULL;
}

static int var_slot(const es_variable *v) { return (int)(v - VARIABLES); }

static double *entry_f64(es_instance *c, int e) { return (double *)(intptr_t)c->table[3 * e]; }
__attribute__((unused)) static int64_t entry_n0(es_instance *c, int e) { return c->table[3 * e + 1]; }
static const es_variable *find_name(const char *name)
{
    for (int i = 0; i < N_VARIABLES; ++i)
        if (!strcmp(VARIABLES[i].name, name)) return &VARIABLES[i];
    return NULL;
}
__attribute__((unused)) static double value_of(es_instance *c, const char *name)
{
    const es_variable *v = find_name(name);
    if (!v) return NAN;
    if (v->entry >= 0) return entry_f64(c, v->entry)[v->index];
    return c->values[var_slot(v)];
}

__attribute__((unused)) static double *extra(es_instance *c, const char *name, int64_t *n0, int64_t *n1)
{
    for (int i = 0; i < c->res.n; ++i)
        if (c->res.hdr[i]->kind == 2 && !strncmp(c->res.hdr[i]->name, name, 32)) {
            if (n0) *n0 = c->res.hdr[i]->n0;
            if (n1) *n1 = c->res.hdr[i]->n1;
            return c->res.data[i];
        }
    return NULL;
}

/* The file path of resources/<file> from the resourceLocation URI: file:///abs/path, file:/abs/path or
 * file://localhost/abs/path, percent escapes decoded; on Windows file:///C:/dir gives C:/dir. A location that is
 * no URI is taken as a folder. */
static int hex_digit(char ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

static void resource_path(char *out, size_t size, const char *location, const char *file)
{
    const char *loc = location ? location : "";
    char folder[4096];
    size_t j = 0;
    if (!strncmp(loc, "file:", 5)) {
        loc += 5;
        if (!strncmp(loc, "//localhost/", 12)) loc += 11;
        else if (!strncmp(loc, "///", 3)) loc += 2;
#ifdef _WIN32
        if (loc[0] == '/' && loc[1] && loc[2] == ':') ++loc; /* /C:/dir */
#endif
        for (; *loc && j + 1 < sizeof folder; ++loc) {
            int hi = loc[0] == '%' ? hex_digit(loc[1]) : -1, lo = hi >= 0 ? hex_digit(loc[2]) : -1;
            if (lo >= 0) { folder[j++] = (char)(16 * hi + lo); loc += 2; }
            else folder[j++] = *loc;
        }
    } else {
        for (; *loc && j + 1 < sizeof folder; ++loc) folder[j++] = *loc;
    }
    folder[j] = 0;
    snprintf(out, size, "%s%s%s", folder, (j && folder[j - 1] != '/' && folder[j - 1] != '\\') ? "/" : "", file);
}

/* Read resources/native.bin: 0 and a logged message if it is missing or corrupt. */
static int load_resources(es_instance *c, const char *location)
{
    char path[4096];
    resource_path(path, sizeof path, location, "native.bin");
    FILE *f = fopen(path, "rb");
    if (!f) { logf_(c, fmi2Error, "logStatusError", "%s: cannot open the frozen model %s (resourceLocation %s)", NAME, path, location ? location : "(none)"); return 0; }
    unsigned char head[24];
    if (fread(head, 1, 24, f) != 24 || memcmp(head, "ESNATIV1", 8)) {
        fclose(f);
        logf_(c, fmi2Error, "logStatusError", "%s: %s is not a native model file (bad header)", NAME, path);
        return 0;
    }
    uint64_t size, hash;
    memcpy(&size, head + 8, 8);
    memcpy(&hash, head + 16, 8);
    if (size > (1ULL << 32)) { fclose(f); logf_(c, fmi2Error, "logStatusError", "%s: %s is corrupt (size %llu in its header)", NAME, path, (unsigned long long)size); return 0; }
    char *blob = malloc(size ? size : 1);
    size_t got = blob ? fread(blob, 1, size, f) : 0;
    int extra_byte = fgetc(f) != EOF;
    fclose(f);
    if (!blob || got != size || extra_byte) {
        free(blob);
        logf_(c, fmi2Error, "logStatusError", "%s: %s is corrupt: %zu bytes of payload, its header says %llu", NAME, path, got + (size_t)extra_byte, (unsigned long long)size);
        return 0;
    }
    if (fnv1a((unsigned char *)blob, size) != hash) {
        free(blob);
        logf_(c, fmi2Error, "logStatusError", "%s: %s is corrupt (its hash does not match its header)", NAME, path);
        return 0;
    }
    uint32_t n;
    memcpy(&n, blob, 4);
    c->res.blob = blob;
    c->res.n = (int)n;
    c->res.hdr = calloc(n ? n : 1, sizeof *c->res.hdr);
    c->res.data = calloc(n ? n : 1, sizeof *c->res.data);
    size_t at = 8;
    for (uint32_t i = 0; i < n; ++i) {
        if (at + sizeof(es_array_header) > size) goto bad;
        es_array_header *h = (es_array_header *)(blob + at);
        at += sizeof(es_array_header);
        if (h->n0 < 0 || h->n1 < 0 || (uint64_t)(h->n0 * h->n1) * 8 > size - at) goto bad;
        c->res.hdr[i] = h;
        c->res.data[i] = (double *)(blob + at);
        at += (size_t)(h->n0 * h->n1) * 8;
    }
    if (at != size) goto bad;
    return 1;
bad:
    logf_(c, fmi2Error, "logStatusError", "%s: %s is corrupt (its arrays do not fit its size)", NAME, path);
    return 0;
}

/* The table over the arrays: shared ones point into the resources, mutable ones into the instance's block. */
static int build_table(es_instance *c)
{
    size_t size = 0;
    int n = 0;
    for (int i = 0; i < c->res.n; ++i) {
        if (c->res.hdr[i]->kind == 2) continue;
        ++n;
        if (c->res.hdr[i]->kind == 1) size += (size_t)(c->res.hdr[i]->n0 * c->res.hdr[i]->n1) * 8;
    }
    c->n_entries = n;
    c->table = calloc(3 * (size_t)n + 1, sizeof(int64_t));
    c->mutable_block = malloc(size ? size : 8);
    c->initial_block = malloc(size ? size : 8);
    c->mutable_size = size;
    if (!c->table || !c->mutable_block || !c->initial_block) return 0;
    size_t at = 0;
    int e = 0;
    for (int i = 0; i < c->res.n; ++i) {
        es_array_header *h = c->res.hdr[i];
        if (h->kind == 2) continue;
        size_t bytes = (size_t)(h->n0 * h->n1) * 8;
        double *p = c->res.data[i];
        if (h->kind == 1) {
            memcpy(c->mutable_block + at, p, bytes);
            p = (double *)(c->mutable_block + at);
            at += bytes;
        }
        c->table[3 * e] = (int64_t)(intptr_t)p;
        c->table[3 * e + 1] = h->n0;
        c->table[3 * e + 2] = h->n1;
        ++e;
    }
    memcpy(c->initial_block, c->mutable_block, size);
    return 1;
}

/* resources/start_values.json, the start values of an SSP's copy of this FMU (elevator_sway.fmu.ssp
 * with_start_values): a flat JSON object {"name": number | true | false, ...}. 1 if read (or absent), 0 and a
 * logged message if it cannot be used (malformed, an unknown name, a frozen parameter at another value). */
static int read_start_values(es_instance *c, const char *location)
{
    for (int i = 0; i < N_VARIABLES; ++i) c->starts[i] = VARIABLES[i].start;
    char path[4096];
    resource_path(path, sizeof path, location, "start_values.json");
    FILE *f = fopen(path, "rb");
    if (!f) return 1;
    char text[65536];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = 0;
    c->has_start_values = 1;
    char *p = strchr(text, '{');
    if (!p) goto bad;
    for (;;) {
        char *q = strchr(p, '"');
        if (!q) break;
        char *end = strchr(q + 1, '"');
        if (!end) goto bad;
        *end = 0;
        const es_variable *v = find_name(q + 1);
        if (!v) { logf_(c, fmi2Error, "logStatusError", "%s: %s names no variable %s", NAME, path, q + 1); return 0; }
        char *colon = strchr(end + 1, ':');
        if (!colon) goto bad;
        char *val = colon + 1;
        while (*val == ' ' || *val == '\n' || *val == '\t' || *val == '\r') ++val;
        double x;
        char *after;
        if (!strncmp(val, "true", 4)) { x = 1.0; after = val + 4; }
        else if (!strncmp(val, "false", 5)) { x = 0.0; after = val + 5; }
        else { x = strtod(val, &after); if (after == val) goto bad; }
        if ((v->flags & F_FROZEN) && x != v->start) {
            logf_(c, fmi2Error, "logStatusError", "%s = %s in %s: this native FMU was built for %s = %s %s, frozen with the model's setup; rebuild with python build_fmu.py --native --set %s=%s", v->name, num(x), path, v->name, num(v->start), v->unit, v->name, num(x));
            return 0;
        }
        c->starts[var_slot(v)] = x;
        p = after;
    }
    return 1;
bad:
    logf_(c, fmi2Error, "logStatusError", "%s: %s is not a flat JSON object of start values", NAME, path);
    return 0;
}

static void set_defaults(es_instance *c)
{
    memcpy(c->mutable_block, c->initial_block, c->mutable_size);
    for (int i = 0; i < N_VARIABLES; ++i) {
        c->values[i] = c->starts[i];
        if (VARIABLES[i].entry >= 0 && (VARIABLES[i].causality == 'i' || VARIABLES[i].causality == 'p')) entry_f64(c, VARIABLES[i].entry)[VARIABLES[i].index] = c->starts[i];
    }
    c->time = 0.0;
    c->failed = 0;
    c->retune_pending = 0;
    c->state = ST_INSTANTIATED;
}

/* ---- the three models' start and step ----------------------------------------------------------------------- */
static int step_follows(double t, double h, double now)
{
    return isfinite(h) && h > 0 && isfinite(t) && fabs(t - now) <= 1e-9 * fmax(1.0, fabs(t));
}

static fmi2Status refuse_step(es_instance *c, double t, double h, double now)
{
    if (!(isfinite(h) && h > 0)) return fail(c, "communication step size = %s s must be > 0", num(h));
    return fail(c, "communication point t = %s s does not match the component's time %.12g s (steps must follow each other without gaps)", num(t), now);
}

#ifdef MODEL_ELEVATORROPECARRAIL
/* elevator_sway.inputs.INPUTS and INPUT_UNITS */
static const char *INPUT_NAMES[ES_N_INPUTS] = ES_INPUT_NAMES;
static const char *INPUT_UNITS[ES_N_INPUTS] = ES_INPUT_UNITS;

/* The input rule's answer in words (as elevator_sway.inputs.input_error). */
static fmi2Status input_refused(es_instance *c, int code, const double *u, const char *what)
{
    int rule = code / 16, col = code % 16;
    double *cfg = entry_f64(c, ES_E_CFG); /* kernels.ELEVATOR_CFG */
    double l_lo = cfg[ES_EC_L_LO], l_hi = cfg[ES_EC_L_HI], g = cfg[ES_EC_G], rho = cfg[ES_EC_RHO], m_car = cfg[ES_EC_M_CAR];
    const char *n = INPUT_NAMES[col], *unit = INPUT_UNITS[col];
    double v = u[col];
    switch (rule) {
    case 1: return fail(c, "%s%s = %s %s is not finite", what, n, num(v), unit);
    case 2: return fail(c, "%s%s = %s %s is outside the hoistway: the rope length must lie in [%g, %g] m (top landing to bottom landing)", what, n, num(v), unit, l_lo, l_hi);
    case 3: return fail(c, "%s%s = %s %s is outside (-g, g) = (-%s, %s) m/s2 (at a >= g the rope goes slack; beyond -g no elevator drive goes)", what, n, num(v), unit, num(g), num(g));
    default: {
        double v_crit = sqrt((m_car + rho * u[ES_U_L]) * (g - u[ES_U_A]) / rho);
        return fail(c, "%s%s = %s %s reaches the rope's critical speed %.4g m/s (MODEL.md 3 needs T - rho v^2 > 0)", what, n, num(v), unit, v_crit);
    }
    }
}

static fmi2Status model_start(es_instance *c)
{
    int64_t n_starts, n_state;
    double *ls = extra(c, "start.l", &n_starts, NULL);
    double *xs = extra(c, "start.X", NULL, &n_state);
    double *dts = extra(c, "start.dt", NULL, NULL);
    double *u = entry_f64(c, ES_E_U);
    if (!ls || !xs || !dts) return fail(c, "the frozen model has no parked starts");
    int code = es_rule_ElevatorRopeCarRail(c->table, 0.0, 0.0);
    if (code > 0) return input_refused(c, code, u, "");
    int k = -1;
    for (int i = 0; i < n_starts; ++i)
        if (fabs(ls[i] - u[2]) <= 1e-9 * fmax(1.0, fabs(u[2]))) { k = i; break; }
    if (k < 0)
        return fail(c, "drive.l = %s m at the start: this native build froze the parked equilibrium at the landings' rope lengths only (%g ... %g m, %d lengths: H - z_c(k) - h_T); start at a landing, or use the pythonfmu FMU", num(u[2]), ls[0], ls[n_starts - 1], (int)n_starts);
    if (n_state != entry_n0(c, ES_E_X)) return fail(c, "the frozen model's state size does not match its table");
    memcpy(entry_f64(c, ES_E_X), xs + k * n_state, (size_t)n_state * 8);
    int r = XCAT(es_start_, MODEL_IDENTIFIER)(c->table, c->time, dts[k]);
    if (r != DONE) return fail(c, "the parameters give a degenerate system (a division by zero in the assembly)");
    return fmi2OK;
}

/* the frozen Zhai step of a stability key, or 0 */
static double frozen_dt(es_instance *c, const double *key)
{
    int64_t n;
    double *keys = extra(c, "dt.keys", &n, NULL);
    if (!keys) return 0.0;
    long lo = 0, hi = (long)n - 1;
    while (lo <= hi) { /* sorted by (lo, hi, a_min) */
        long mid = (lo + hi) / 2;
        const double *k = keys + 4 * mid;
        int cmp = 0;
        for (int j = 0; j < 3 && !cmp; ++j) cmp = (k[j] < key[j]) ? -1 : (k[j] > key[j]) ? 1 : 0;
        if (!cmp) return k[3];
        if (cmp < 0) lo = mid + 1; else hi = mid - 1;
    }
    return 0.0;
}

static fmi2Status model_step(es_instance *c, double t, double h)
{
    double *carry = entry_f64(c, ES_E_CARRY), *work = entry_f64(c, ES_E_WORK), *u = entry_f64(c, ES_E_U);
    if (!step_follows(t, h, carry[ES_K_T])) return refuse_step(c, t, h, carry[ES_K_T]);
    for (int attempt = 0; attempt < 3; ++attempt) {
        int r = es_step_ElevatorRopeCarRail(c->table, t, h);
        if (r == DONE) { c->time = carry[ES_K_T]; return fmi2OK; }
        if (r == NEED_SETUP) {
            double *key = work + ES_W_KEY;
            double dt = frozen_dt(c, key);
            if (dt == 0.0)
                return fail(c, "no frozen stability bound for rope lengths [%s, %s] m at accelerations down to %s m/s2: this native build froze the ranges of rope lengths up to 4 m on the 0.5 m grid (a communication step that travels at most 3.5 m), at drive.a >= -1.5 m/s2; take smaller steps, or use the pythonfmu FMU", num(key[0]), num(key[1]), num(key[2]));
            double *table = entry_f64(c, ES_E_DT);
            int64_t cap = entry_n0(c, ES_E_DT);
            int64_t n = (int64_t)work[ES_W_N_DT];
            if (n >= cap) n = 0;
            table[4 * n] = key[0]; table[4 * n + 1] = key[1]; table[4 * n + 2] = key[2]; table[4 * n + 3] = dt;
            work[ES_W_N_DT] = (double)(n + 1);
            continue;
        }
        if (r == DECLINED) {
            int code = es_rule_ElevatorRopeCarRail(c->table, 0.0, 0.0);
            if (code > 0) return input_refused(c, code, u, "");
            code = es_rule_ElevatorRopeCarRail(c->table, 1.0, 0.0);
            if (code > 0) return input_refused(c, code, work + ES_W_END, "the inputs carried forward over the step leave the model's range: ");
            return fail(c, "the step from t = %s s over h = %s s was refused", num(t), num(h));
        }
        if (r == -1 || work[ES_W_STATUS] == ES_IN_PROGRESS)
            return fail(c, "the integration diverged (the compiled step stopped part way: a division by zero; the state or inputs left the model) near t = %.4f s", carry[ES_K_T]);
        return fail(c, "the integration diverged (%s) near t = %.4f s with dt = %g s; reduce dt or check the inputs", work[ES_W_STATUS] == 1.0 ? "non-finite state" : "state beyond physical bounds", carry[ES_K_T], carry[ES_K_DT]);
    }
    return fail(c, "the elevator step found no cached stability bound after adding it");
}
#endif

#ifdef MODEL_BUILDINGSWAY
/* BuildingComponent's start, step and retune, all compiled (the parameters are bound to the table's tune entry) */
static fmi2Status model_start(es_instance *c)
{
    if (es_start_BuildingSway(c->table, c->time, 0.0) != DONE) return fail(c, "the building's start failed");
    return fmi2OK;
}

static fmi2Status model_retune(es_instance *c)
{
    c->retune_pending = 0;
    if (es_retune_BuildingSway(c->table, 0.0, 0.0) != DONE) return fail(c, "changing a tunable parameter failed");
    return fmi2OK;
}

static fmi2Status model_step(es_instance *c, double t, double h)
{
    double *state = entry_f64(c, ES_B_STATE), *in = entry_f64(c, ES_B_IN);
    if (!step_follows(t, h, state[ES_BS_T])) return refuse_step(c, t, h, state[ES_BS_T]);
    if (c->retune_pending && model_retune(c) != fmi2OK) return fmi2Error;
    int r = es_step_BuildingSway(c->table, t, h);
    if (r == NEED_SETUP) { /* the modal oscillator's exact step for a new h (BuildingComponent.step) */
        if (es_setup_BuildingSway(c->table, h, 0.0) != DONE) return fail(c, "the building's propagator for h = %s s failed", num(h));
        r = es_step_BuildingSway(c->table, t, h);
    }
    if (r == DONE) { c->time = state[ES_BS_T]; return fmi2OK; }
    double ga = in[ES_BI_GROUND_A], wind = in[ES_BI_WIND];
    if (!isfinite(ga)) return fail(c, "ground.a = %s is not finite", num(ga));
    if (!isfinite(wind)) return fail(c, "wind.F = %s is not finite", num(wind));
    if (fabs(ga) > ES_MAX_GROUND_ACCELERATION) /* elevator_sway.building.MAX_GROUND_ACCELERATION */
        return fail(c, "ground.a = %s m/s2 is outside [-%s, %s] m/s2 (10 g)", num(ga), num(ES_MAX_GROUND_ACCELERATION), num(ES_MAX_GROUND_ACCELERATION));
    if (r == DIVERGED) return fail(c, "the building model diverged at t = %.6g s", t + h);
    const double *cfg = entry_f64(c, ES_B_CFG);
    if (r == DECLINED && cfg[ES_BC_MODAL] == 0.0) { /* the sine's phase beyond elementary.TRIG_MAX: BuildingComponent._phase_refused */
        double w = cfg[ES_BC_OMEGA], t_ref = cfg[ES_BC_T_REF];
        return fail(c, "the sine building's phase %s rad at t = %s s exceeds elementary.TRIG_MAX = %s rad: at T1 = %s s it cannot run beyond t = %s s",
                    pyfloat(w * (t + h - t_ref)), pyfloat(t + h), pyfloat(ES_TRIG_MAX), pyfloat(value_of(c, "T1")), pyfloat(t_ref + ES_TRIG_MAX / w));
    }
    return fail(c, "the building step from t = %s s over h = %s s was refused", num(t), num(h));
}
#endif

#ifdef MODEL_ELEVATORDRIVE
/* DriveComponent's setup and step, compiled: the run's parameters are bound to the table's run entry
 * (native.DRIVE_RUN), its start (kernels.drive_configure) constructs the profile (profile.profile_fill) and
 * reports the stage times it solved after them (native.DRIVE_REPORT); the step acts on command.l itself
 * (kernels.drive_plan). The messages are the pythonfmu FMU's, as its initialisation and step log them. */
static fmi2Status drive_refused(es_instance *c, int code, const double *p)
{
    const char *what = "initialisation: ProfileError: ";
    double direction = p[ES_DR_DIRECTION], l_total = p[ES_DR_L_TOTAL], t_total = p[ES_DR_T_TOTAL];
    double v_max = p[ES_DR_V_MAX], a_max = p[ES_DR_A_MAX];
    switch (code) {
    case ES_PE_DIRECTION: return fail(c, "initialisation: ValueError: direction = %g must be 1 (up) or -1 (down)", direction);
    case ES_PE_T_START: return fail(c, "%st_start = %s must be >= 0", what, pyfloat(p[ES_DR_T_START]));
    case ES_PE_L_TOTAL: return fail(c, "%sl_total = %s must be a finite number > 0", what, pyfloat(l_total));
    case ES_PE_T_TOTAL: return fail(c, "%st_total = %s must be a finite number > 0", what, pyfloat(t_total));
    case ES_PE_V_MAX: return fail(c, "%sv_max = %s must be a finite number > 0", what, pyfloat(v_max));
    case ES_PE_A_MAX: return fail(c, "%sa_max = %s must be a finite number > 0", what, pyfloat(a_max));
    case ES_PE_A_MAX_LIMIT: return fail(c, "%sa_max = %s m/s2 exceeds the allowed %s m/s2 (MODEL.md \u00a78)", what, pyfloat(a_max), pyfloat(ES_A_MAX_LIMIT));
    case ES_PE_T_J: case ES_PE_T_A: case ES_PE_T_V: {
        int k = code == ES_PE_T_J ? 0 : code == ES_PE_T_A ? 1 : 2;
        static const char *names[3] = {"t_j", "t_a", "t_v"};
        return fail(c, "%sl_total = %s m, t_total = %s s, v_max = %s m/s, a_max = %s m/s2 give a negative stage time %s = %.4g s: no seven-stage profile fits; need l_total/v_max + v_max/a_max <= t_total <= min(l_total/v_max + 2 v_max/a_max, 2 l_total/v_max) = [%.4g, %.4g] s",
                    what, pyfloat(l_total), pyfloat(t_total), pyfloat(v_max), pyfloat(a_max), names[k], p[ES_DR_T_J + k], p[ES_DR_T_TOTAL_MIN], p[ES_DR_T_TOTAL_MAX]);
    }
    case ES_DE_ROPE_LENGTH: {
        double l_start = p[ES_DR_L_START], l_end = p[ES_DR_PARKED] != 0.0 ? l_start : l_start - direction * l_total;
        return fail(c, "initialisation: ParameterError: l_start = %g m with l_total = %g m (%s) runs from a rope length of %g m to %g m: it must stay > 0", l_start, l_total, direction == 1.0 ? "up" : "down", l_start, l_end);
    }
    case ES_DE_V_MAX: return fail(c, "initialisation: ParameterError: v_max = %s must lie in (0, %g]", pyfloat(v_max), ES_V_MAX_LIMIT);
    case ES_DE_A_MAX: return fail(c, "initialisation: ParameterError: a_max = %s must lie in (0, %g]", pyfloat(a_max), ES_A_MAX_LIMIT);
    default: return fail(c, "initialisation: the drive's start failed (code %d)", code);
    }
}

static fmi2Status model_start(es_instance *c)
{
    double *p = entry_f64(c, ES_D_RUN);
    if (entry_n0(c, ES_D_RUN) != ES_N_RUN) return fail(c, "the frozen model's run entry does not match this binary");
    if (p[ES_DR_DIRECTION] != 1.0 && p[ES_DR_DIRECTION] != -1.0) return drive_refused(c, ES_PE_DIRECTION, p);
    int r = es_start_ElevatorDrive(c->table, c->time, 0.0);
    return r == DONE ? fmi2OK : drive_refused(c, r, p);
}

static fmi2Status model_step(es_instance *c, double t, double h)
{
    double *state = entry_f64(c, ES_D_STATE), command = entry_f64(c, ES_D_IN)[ES_DI_COMMAND];
    if (!step_follows(t, h, state[ES_DS_T])) return refuse_step(c, t, h, state[ES_DS_T]);
    int r = es_step_ElevatorDrive(c->table, t, h);
    if (r == DONE || r == ES_PLANNED) { c->time = state[ES_DS_T]; return fmi2OK; }
    if (r == -1) return fail(c, "step at t = %.9g s (h = %g s): the drive's compiled step stopped part way (a division by zero)", t, h);
    if (!(isfinite(command) && command >= 0.0))
        return fail(c, "step at t = %.9g s (h = %g s): InputError: command.l = %s m must be a rope length > 0, or 0 for no command", t, h, pyfloat(command));
    if (r == DECLINED && t < 0.0) /* a run from rest starts at t: the profile takes t_start >= 0 only */
        return fail(c, "step at t = %.9g s (h = %g s): ProfileError: t_start = %s must be >= 0", t, h, pyfloat(t));
    return fail(c, "step at t = %.9g s (h = %g s): the drive could not construct a run to command.l = %s m", t, h, pyfloat(command));
}
#endif

/* ---- FMI 2.0 ------------------------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    (void)n; (void)categories;
    if (!comp) return fmi2Error;
    ((es_instance *)comp)->logging = loggingOn != 0;
    return fmi2OK;
}

static void free_instance(es_instance *c)
{
    if (!c) return;
    free(c->res.blob); free(c->res.hdr); free(c->res.data);
    free(c->table); free(c->mutable_block); free(c->initial_block); free(c->instance);
    free(c);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    es_instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    c->instance = strdup(instanceName ? instanceName : NAME);
    c->logging = loggingOn != 0;
    if (fmuType != fmi2CoSimulation) {
        logf_(c, fmi2Error, "logStatusError", "%s: only co-simulation is supported", NAME);
        free_instance(c);
        return NULL;
    }
    if (!read_start_values(c, fmuResourceLocation)) {
        free_instance(c);
        return NULL;
    }
    /* an SSP's copy with other start values has a GUID of its own (and its start_values.json) */
    if (fmuGUID && strcmp(fmuGUID, MODEL_GUID) && !c->has_start_values) {
        logf_(c, fmi2Error, "logStatusError", "%s: GUID %s does not match this binary's %s", NAME, fmuGUID, MODEL_GUID);
        free_instance(c);
        return NULL;
    }
    if (!load_resources(c, fmuResourceLocation) || !build_table(c)) {
        free_instance(c);
        return NULL;
    }
    set_defaults(c);
    logf_(c, fmi2OK, "logAll", "%s: native build, frozen model loaded", NAME);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) { free_instance((es_instance *)comp); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    es_instance *c = comp;
    if (!c) return fmi2Error;
    if (c->failed) return fmi2Error;
    if (c->state != ST_INSTANTIATED) return fail(c, "fmi2SetupExperiment is allowed only before initialisation");
    if (!isfinite(startTime)) return fail(c, "startTime = %g s is not finite", startTime);
    c->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp)
{
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    if (c->state != ST_INSTANTIATED) return fail(c, "fmi2EnterInitializationMode: not in the instantiated state");
    c->state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp)
{
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    if (c->state != ST_INIT) return fail(c, "fmi2ExitInitializationMode: not in initialisation mode");
    fmi2Status s = model_start(c);
    if (s != fmi2OK) return s;
    c->state = ST_RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp)
{
    es_instance *c = comp;
    if (!c) return fmi2Error;
    c->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp)
{
    es_instance *c = comp;
    if (!c) return fmi2Error;
    set_defaults(c);
    return fmi2OK;
}

static int in_range(const es_variable *v, double x)
{
    if (!isfinite(x)) return 0;
    if (v->flags & F_LO) { if ((v->flags & F_LO_OPEN) ? !(x > v->lo) : !(x >= v->lo)) return 0; }
    if (v->flags & F_HI) { if ((v->flags & F_HI_OPEN) ? !(x < v->hi) : !(x <= v->hi)) return 0; }
    return 1;
}

static fmi2Status set_value(es_instance *c, fmi2ValueReference vr, double x, char type)
{
    const es_variable *v = find_vr(vr);
    if (!v || v->type != type) return fail(c, "value reference %u is no %s variable of %s", vr, type == 'R' ? "Real" : type == 'I' ? "Integer" : "Boolean", NAME);
    if (v->causality == 'o' || v->causality == 'l') return fail(c, "%s is an %s variable: it cannot be set", v->name, v->causality == 'o' ? "output" : "local");
    if (v->causality == 'p' && (v->flags & F_FROZEN)) {
        if (x == v->start) return fmi2OK;
        return fail(c, "%s = %s: this native FMU was built for %s = %s %s, frozen with the model's setup; rebuild with python build_fmu.py --native --set %s=%s (or use the pythonfmu FMU, where it can be set)", v->name, num(x), v->name, num(v->start), v->unit, v->name, num(x));
    }
    int retune = 0;
    if (v->causality == 'p' && c->state != ST_INSTANTIATED && c->state != ST_INIT) {
        if (!(v->flags & F_TUNABLE))
            return fail(c, "%s is a fixed parameter: it can be set only before the end of initialisation", v->name);
        retune = 1; /* a tunable parameter between communication points: applied before the next step */
    }
    if (!in_range(v, x)) {
        if (!isfinite(x)) return fail(c, "%s = %s %s is not finite", v->name, num(x), v->unit);
        return fail(c, "%s = %s %s is outside its range %s%g, %g%s %s", v->name, num(x), v->unit, (v->flags & F_LO_OPEN) ? "(" : "[", (v->flags & F_LO) ? v->lo : -INFINITY, (v->flags & F_HI) ? v->hi : INFINITY, (v->flags & F_HI_OPEN) ? ")" : "]", v->unit);
    }
    if (type == 'I' && v->causality == 'p' && !strcmp(v->name, "direction") && x != 1.0 && x != -1.0)
        return fail(c, "direction = %g must be 1 (up) or -1 (down)", x);
    double *slot = v->entry >= 0 ? &entry_f64(c, v->entry)[v->index] : &c->values[var_slot(v)];
    if (retune && x != *slot) c->retune_pending = 1;
    *slot = x;
    c->values[var_slot(v)] = x;
    return fmi2OK;
}

static fmi2Status get_value(es_instance *c, fmi2ValueReference vr, double *x, char type)
{
    const es_variable *v = find_vr(vr);
    if (!v || v->type != type) return fail(c, "value reference %u is no %s variable of %s", vr, type == 'R' ? "Real" : type == 'I' ? "Integer" : "Boolean", NAME);
    if (!strcmp(v->name, "fmu.failed")) *x = c->failed;
    else if (!strcmp(v->name, "fmu.python_steps")) *x = 0.0;
    else if (v->entry >= 0) *x = entry_f64(c, v->entry)[v->index];
    else *x = c->values[var_slot(v)];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i)
        if (set_value(c, vr[i], value[i], 'R') != fmi2OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i)
        if (set_value(c, vr[i], (double)value[i], 'I') != fmi2OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i)
        if (set_value(c, vr[i], value[i] ? 1.0 : 0.0, 'B') != fmi2OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr; (void)value;
    es_instance *c = comp;
    if (!c) return fmi2Error;
    return nvr ? fail(c, "%s has no String variables", NAME) : fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    es_instance *c = comp;
    if (!c) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i)
        if (get_value(c, vr[i], &value[i], 'R') != fmi2OK) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    es_instance *c = comp;
    if (!c) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        double x;
        if (get_value(c, vr[i], &x, 'I') != fmi2OK) return fmi2Error;
        value[i] = (fmi2Integer)x;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    es_instance *c = comp;
    if (!c) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        double x;
        if (get_value(c, vr[i], &x, 'B') != fmi2OK) return fmi2Error;
        value[i] = x != 0.0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr; (void)value;
    es_instance *c = comp;
    if (!c) return fmi2Error;
    return nvr ? fail(c, "%s has no String variables", NAME) : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    es_instance *c = comp;
    if (!c || c->failed) return fmi2Error;
    if (c->state != ST_RUNNING) return fail(c, "fmi2DoStep: the instance is %s", c->state == ST_TERMINATED ? "terminated" : "not initialised");
    return model_step(c, t, h);
}

fmi2Status fmi2CancelStep(fmi2Component comp) { (void)comp; return fmi2Error; }

static fmi2Status no_status(fmi2Component comp)
{
    es_instance *c = comp;
    if (c) fail(c, "%s has no asynchronous step status", NAME);
    return fmi2Discard;
}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)s; (void)v; return no_status(c); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)s; (void)v; return no_status(c); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)s; (void)v; return no_status(c); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)s; (void)v; return no_status(c); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)s; (void)v; return no_status(c); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return comp ? fail(comp, "%s cannot interpolate inputs (canInterpolateInputs = false)", NAME) : fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return comp ? fail(comp, "%s provides no output derivatives", NAME) : fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return comp ? fail(comp, "%s provides no directional derivatives", NAME) : fmi2Error;
}

/* ---- state --------------------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *out)
{
    es_instance *c = comp;
    if (!c || !out) return fmi2Error;
#ifdef MODEL_BUILDINGSWAY
    if (c->retune_pending && !c->failed) model_retune(c); /* the saved arrays belong to the saved parameters */
#endif
    es_state *s = *out ? (es_state *)*out : calloc(1, sizeof *s);
    if (!s) return fail(c, "out of memory");
    if (s->size != c->mutable_size) { free(s->block); s->block = malloc(c->mutable_size ? c->mutable_size : 8); s->size = c->mutable_size; }
    if (!s->block) return fail(c, "out of memory");
    memcpy(s->block, c->mutable_block, c->mutable_size);
    memcpy(s->values, c->values, sizeof c->values);
    s->time = c->time; s->state = c->state; s->failed = c->failed;
    *out = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    es_instance *c = comp;
    es_state *s = state;
    if (!c) return fmi2Error;
    if (!s || s->size != c->mutable_size) return fail(c, "fmi2SetFMUstate: not a state of this FMU");
    memcpy(c->mutable_block, s->block, c->mutable_size);
    memcpy(c->values, s->values, sizeof c->values);
    c->time = s->time; c->state = s->state; c->failed = s->failed;
    c->retune_pending = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    (void)comp;
    if (state && *state) { es_state *s = *state; free(s->block); free(s); *state = NULL; }
    return fmi2OK;
}

#define SER_MAGIC "ESSTATE1"
static size_t serial_size(es_instance *c) { return 8 + 8 + 16 + 8 + sizeof c->values + c->mutable_size; }

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)state;
    es_instance *c = comp;
    if (!c || !size) return fmi2Error;
    *size = serial_size(c);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte data[], size_t size)
{
    es_instance *c = comp;
    es_state *s = state;
    if (!c) return fmi2Error;
    if (!s || s->size != c->mutable_size || size < serial_size(c)) return fail(c, "fmi2SerializeFMUstate: wrong state or buffer size");
    char *p = data;
    memcpy(p, SER_MAGIC, 8); p += 8;
    uint64_t hash = fnv1a((const unsigned char *)MODEL_GUID, strlen(MODEL_GUID));
    memcpy(p, &hash, 8); p += 8;
    int32_t st[4] = {s->state, s->failed, 0, 0};
    memcpy(p, st, 16); p += 16;
    memcpy(p, &s->time, 8); p += 8;
    memcpy(p, s->values, sizeof s->values); p += sizeof s->values;
    memcpy(p, s->block, s->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state)
{
    es_instance *c = comp;
    if (!c || !state) return fmi2Error;
    const char *p = serializedState;
    uint64_t hash = fnv1a((const unsigned char *)MODEL_GUID, strlen(MODEL_GUID)), got;
    if (size != serial_size(c) || memcmp(p, SER_MAGIC, 8)) return fail(c, "fmi2DeSerializeFMUstate: not a serialised state of %s (size %zu, expected %zu)", NAME, size, serial_size(c));
    memcpy(&got, p + 8, 8);
    if (got != hash) return fail(c, "fmi2DeSerializeFMUstate: a state of another build (GUID)");
    es_state *s = calloc(1, sizeof *s);
    if (!s) return fail(c, "out of memory");
    s->block = malloc(c->mutable_size ? c->mutable_size : 8);
    s->size = c->mutable_size;
    if (!s->block) { free(s); return fail(c, "out of memory"); }
    p += 16;
    int32_t st[4];
    memcpy(st, p, 16); p += 16;
    s->state = st[0]; s->failed = st[1];
    memcpy(&s->time, p, 8); p += 8;
    memcpy(s->values, p, sizeof s->values); p += sizeof s->values;
    memcpy(s->block, p, s->size);
    if (*state) { es_state *old = *state; free(old->block); free(old); }
    *state = s;
    return fmi2OK;
}
