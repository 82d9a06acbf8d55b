/* A native FMI 2.0 host (dlopen) that drives two LIPM FMUs with the same calls: ipm's LIPM.fmu and
 * the hand-written C peer (lipm_fmu.c). Both are loaded into this one process and measured in
 * alternation, so machine load hits both alike and the ratio of their medians is fair.
 *
 *   fmu_host check    OURS_DIR C_DIR              same trajectories (1e-12), exit 1 if not
 *   fmu_host time     OURS_DIR C_DIR [REPS]       medians per scenario, one JSON line each
 *   fmu_host count    DIR SCENARIO CALLS          one FMU, one scenario, CALLS calls: run it under
 *                                                 valgrind --tool=callgrind --toggle-collect=...
 * A DIR is an extracted .fmu (modelDescription.xml, binaries/linux64/<id>.so).
 * Scenarios: rest-1ms, rest-10ms (init.xd0 = 0: the robot stands still), push-1ms, push-10ms
 * (from rest, input.push = 15 N for 0.1 s, then 2.9 s of recovery; the step count is the same
 * simulated time, so h = 10 ms makes ten internal steps per call), getreal (fmi2GetReal of
 * every Real output 0.2 s into the push recovery). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_min.h"
#include "fmu_files.h"

/* Value references shared by both FMUs (ipm's src/unit/model/table.rs; lipm_fmu.c). */
#define VR_XD0 29
#define VR_PUSH 103
#define B_RECOVERED 1
#define B_FALLEN 2
#define PUSH_N 15.0
#define PUSH_S 0.1
#define MAX_OUT 64

typedef struct {
    const char *label;
    char guid[128], id[64], dir[4096];
    void *lib;
    fmi2InstantiateTYPE instantiate;
    fmi2FreeInstanceTYPE free_instance;
    fmi2SetupExperimentTYPE setup;
    fmi2EnterInitializationModeTYPE enter_init;
    fmi2ExitInitializationModeTYPE exit_init;
    fmi2ResetTYPE reset;
    fmi2TerminateTYPE terminate;
    fmi2GetRealTYPE get_real;
    fmi2SetRealTYPE set_real;
    fmi2GetBooleanTYPE get_boolean;
    fmi2DoStepTYPE do_step;
    fmi2Component c;
    fmi2ValueReference out[MAX_OUT];
    size_t n_out;
    double t;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env; (void)cat;
    fprintf(stderr, "[%s status %d] %s\n", name, (int)st, msg);
}
static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};


static void *sym(Fmu *f, const char *name) {
    void *p = dlsym(f->lib, name);
    if (!p) die("missing export", name);
    return p;
}

/* Reads the GUID, model identifier and Real outputs from modelDescription.xml, loads the library. */
static void load(Fmu *f, const char *dir, const char *label) {
    char path[8192];
    f->label = label;
    snprintf(f->dir, sizeof f->dir, "%s", dir);
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = slurp(path);
    if (!attr(xml, NULL, "guid", f->guid, sizeof f->guid)) die("no guid in", path);
    if (!attr(strstr(xml, "<CoSimulation"), NULL, "modelIdentifier", f->id, sizeof f->id))
        die("no CoSimulation modelIdentifier in", path);
    for (const char *v = strstr(xml, "<ScalarVariable"); v; v = strstr(v + 1, "<ScalarVariable")) {
        const char *end = strstr(v, "</ScalarVariable>");
        char caus[32] = "", vr[32] = "";
        const char *real = strstr(v, "<Real");
        if (attr(v, end, "causality", caus, sizeof caus) && strcmp(caus, "output") == 0 && real &&
            real < end && attr(v, end, "valueReference", vr, sizeof vr)) {
            if (f->n_out == MAX_OUT) die("too many outputs in", path);
            f->out[f->n_out++] = (fmi2ValueReference)strtoul(vr, NULL, 10);
        }
    }
    free(xml);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, f->id);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) die("dlopen", dlerror());
    f->instantiate = (fmi2InstantiateTYPE)sym(f, "fmi2Instantiate");
    f->free_instance = (fmi2FreeInstanceTYPE)sym(f, "fmi2FreeInstance");
    f->setup = (fmi2SetupExperimentTYPE)sym(f, "fmi2SetupExperiment");
    f->enter_init = (fmi2EnterInitializationModeTYPE)sym(f, "fmi2EnterInitializationMode");
    f->exit_init = (fmi2ExitInitializationModeTYPE)sym(f, "fmi2ExitInitializationMode");
    f->reset = (fmi2ResetTYPE)sym(f, "fmi2Reset");
    f->terminate = (fmi2TerminateTYPE)sym(f, "fmi2Terminate");
    f->get_real = (fmi2GetRealTYPE)sym(f, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE)sym(f, "fmi2SetReal");
    f->get_boolean = (fmi2GetBooleanTYPE)sym(f, "fmi2GetBoolean");
    f->do_step = (fmi2DoStepTYPE)sym(f, "fmi2DoStep");
    char uri[8300];
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    f->c = f->instantiate(label, fmi2CoSimulation, f->guid, uri, &CALLBACKS, fmi2False, fmi2False);
    if (!f->c) die("fmi2Instantiate failed for", path);
}

static void ok(fmi2Status st, const Fmu *f, const char *call) {
    if (st != fmi2OK) {
        fprintf(stderr, "fmu_host: %s: %s returned %d\n", f->label, call, (int)st);
        exit(2);
    }
}

static void set1(Fmu *f, fmi2ValueReference vr, double v) {
    ok(f->set_real(f->c, &vr, 1, &v), f, "fmi2SetReal");
}

/* A fresh run from the values given (fmi2Reset keeps the instance: no allocation timed). */
static void start(Fmu *f, double xd0) {
    ok(f->reset(f->c), f, "fmi2Reset");
    ok(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), f, "fmi2SetupExperiment");
    ok(f->enter_init(f->c), f, "fmi2EnterInitializationMode");
    if (!isnan(xd0)) set1(f, VR_XD0, xd0);
    ok(f->exit_init(f->c), f, "fmi2ExitInitializationMode");
    f->t = 0.0;
}

/* One step at the master's time n h (not accumulated: what fmusim-like masters send). */
static fmi2Status step(Fmu *f, long n, double h) {
    fmi2Status st = f->do_step(f->c, n * h, h, fmi2True);
    f->t = (n + 1) * h;
    return st;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

typedef struct { const char *name; double h; int push; long calls; } Scenario;
static const Scenario SCENARIOS[] = {
    {"rest-1ms", 1e-3, 0, 3000}, {"rest-10ms", 1e-2, 0, 300},
    {"push-1ms", 1e-3, 1, 3000}, {"push-10ms", 1e-2, 1, 300},
    {"getreal", 1e-3, 1, 3000},
};
#define N_SCENARIOS (sizeof SCENARIOS / sizeof SCENARIOS[0])

static const Scenario *scenario(const char *name) {
    for (size_t i = 0; i < N_SCENARIOS; i++)
        if (strcmp(SCENARIOS[i].name, name) == 0) return &SCENARIOS[i];
    die("unknown scenario", name);
    return NULL;
}

static volatile double sink;

/* Runs `calls` calls of scenario `s` on `f` and returns the seconds the calls took. */
static double run(Fmu *f, const Scenario *s, long calls) {
    double vals[MAX_OUT];
    start(f, 0.0);
    if (strcmp(s->name, "getreal") == 0) {
        set1(f, VR_PUSH, PUSH_N);
        for (long n = 0; n < 200; n++) ok(step(f, n, 1e-3), f, "fmi2DoStep");
        double t0 = now();
        for (long i = 0; i < calls; i++) f->get_real(f->c, f->out, f->n_out, vals);
        double el = now() - t0;
        sink = vals[0];
        return el;
    }
    long push_steps = s->push ? lround(PUSH_S / s->h) : 0;
    if (push_steps) set1(f, VR_PUSH, PUSH_N);
    double t0 = now();
    for (long n = 0; n < calls; n++) {
        if (n == push_steps && push_steps) set1(f, VR_PUSH, 0.0);
        if (step(f, n, s->h) != fmi2OK) die(f->label, "fmi2DoStep failed");
    }
    return now() - t0;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ---- check: the same trajectories. ---- */
typedef struct { const char *name; double xd0, h, seconds, push; } Case;
static const Case CASES[] = {
    {"default experiment (init.xd0 = 0.15), h = 1 ms", NAN, 1e-3, 5.0, 0.0},
    {"default experiment, h = 10 ms", NAN, 1e-2, 5.0, 0.0},
    {"push 15 N for 0.1 s from rest, h = 1 ms", 0.0, 1e-3, 3.0, PUSH_N},
    {"push 15 N for 0.1 s from rest, h = 10 ms", 0.0, 1e-2, 3.0, PUSH_N},
    {"partial internal steps, h = 1.5 ms", NAN, 1.5e-3, 3.0, 0.0},
    {"a fall (init.xd0 = 0.4)", 0.4, 1e-3, 1.0, 0.0},
};

static int check(Fmu *a, Fmu *b) {
    if (a->n_out != b->n_out) die("output lists differ", "different numbers of Real outputs");
    for (size_t i = 0; i < a->n_out; i++)
        if (a->out[i] != b->out[i]) die("output lists differ", "different value references");
    double worst = 0.0;
    int bad = 0;
    for (size_t k = 0; k < sizeof CASES / sizeof CASES[0]; k++) {
        const Case *cs = &CASES[k];
        Fmu *f[2] = {a, b};
        double diff = 0.0;
        long steps = lround(cs->seconds / cs->h), push_steps = lround(PUSH_S / cs->h);
        int flags_equal = 1, recovered = 0, fallen = 0;
        for (int j = 0; j < 2; j++) {
            start(f[j], cs->xd0);
            if (cs->push != 0.0) set1(f[j], VR_PUSH, cs->push);
        }
        for (long n = 0; n <= steps; n++) {
            double v[2][MAX_OUT];
            fmi2Boolean flag[2][2];
            fmi2ValueReference bvr[2] = {B_RECOVERED, B_FALLEN};
            for (int j = 0; j < 2; j++) {
                ok(f[j]->get_real(f[j]->c, f[j]->out, f[j]->n_out, v[j]), f[j], "fmi2GetReal");
                ok(f[j]->get_boolean(f[j]->c, bvr, 2, flag[j]), f[j], "fmi2GetBoolean");
            }
            for (size_t i = 0; i < a->n_out; i++) {
                double d = fabs(v[0][i] - v[1][i]);
                if (!(d <= diff)) diff = isnan(d) ? INFINITY : d;
            }
            flags_equal &= (!flag[0][0] == !flag[1][0]) && (!flag[0][1] == !flag[1][1]);
            recovered |= flag[0][0];
            fallen |= flag[0][1];
            if (n == steps) break;
            for (int j = 0; j < 2; j++) {
                if (cs->push != 0.0 && n == push_steps) set1(f[j], VR_PUSH, 0.0);
                ok(step(f[j], n, cs->h), f[j], "fmi2DoStep");
            }
        }
        int pass = diff <= 1e-12 && flags_equal;
        bad |= !pass;
        if (diff > worst) worst = diff;
        printf("{\"check\": \"%s\", \"steps\": %ld, \"max_abs_diff\": %.3g, \"flags_equal\": %s, "
               "\"recovered\": %s, \"fallen\": %s, \"pass\": %s}\n",
               cs->name, steps, diff, flags_equal ? "true" : "false",
               recovered ? "true" : "false", fallen ? "true" : "false", pass ? "true" : "false");
    }
    printf("{\"check\": \"all\", \"max_abs_diff\": %.3g, \"pass\": %s}\n", worst,
           bad ? "false" : "true");
    return bad;
}

int main(int argc, char **argv) {
    if (argc >= 4 && strcmp(argv[1], "check") == 0) {
        Fmu a = {0}, b = {0};
        load(&a, argv[2], "ours");
        load(&b, argv[3], "c");
        return check(&a, &b);
    }
    if (argc >= 4 && strcmp(argv[1], "time") == 0) {
        Fmu f[2] = {{0}, {0}};
        load(&f[0], argv[2], "ours");
        load(&f[1], argv[3], "c");
        int reps = argc > 4 ? atoi(argv[4]) : 31;
        if (reps < 1) reps = 1;
        for (size_t k = 0; k < N_SCENARIOS; k++) {
            const Scenario *s = &SCENARIOS[k];
            double *ns[2] = {malloc(sizeof(double) * reps), malloc(sizeof(double) * reps)};
            for (int j = 0; j < 2; j++) run(&f[j], s, s->calls); /* warm-up */
            for (int r = 0; r < reps; r++) {
                for (int i = 0; i < 2; i++) {
                    int j = (r + i) % 2; /* alternate which FMU goes first */
                    ns[j][r] = 1e9 * run(&f[j], s, s->calls) / s->calls;
                }
            }
            double mo = median(ns[0], reps), mc = median(ns[1], reps);
            printf("{\"scenario\": \"%s\", \"h\": %g, \"calls\": %ld, \"reps\": %d, "
                   "\"ours_ns\": %.2f, \"c_ns\": %.2f, \"ratio\": %.3f, "
                   "\"ours_ns_min\": %.2f, \"c_ns_min\": %.2f}\n",
                   s->name, s->h, s->calls, reps, mo, mc, mo / mc, ns[0][0], ns[1][0]);
            fflush(stdout);
            free(ns[0]);
            free(ns[1]);
        }
        for (int j = 0; j < 2; j++) f[j].free_instance(f[j].c);
        return 0;
    }
    if (argc >= 5 && strcmp(argv[1], "count") == 0) {
        Fmu f = {0};
        load(&f, argv[2], "fmu");
        const Scenario *s = scenario(argv[3]);
        long calls = atol(argv[4]);
        run(&f, s, calls);
        printf("{\"counted\": \"%s\", \"calls\": %ld}\n", s->name, calls);
        f.free_instance(f.c);
        return 0;
    }
    fprintf(stderr, "usage: fmu_host check|time OURS_DIR C_DIR [REPS] | count DIR SCENARIO CALLS\n");
    return 2;
}
