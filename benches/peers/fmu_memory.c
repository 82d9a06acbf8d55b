/* Resident memory per FMU instance (issue 12, "Memory"): dlopens one extracted FMI 2.0 CS FMU,
 * instantiates N instances, takes each through setup/enter/exit initialisation and one
 * fmi2DoStep of 1 ms, and prints VmRSS (with RssAnon and RssFile) from /proc/self/status before
 * the dlopen, after it, after the N instances and after freeing them, as one JSON line.
 *
 *   fmu_memory DIR N [ENDPOINT]
 *
 * DIR is an extracted .fmu (modelDescription.xml, binaries/linux64/<id>.so). With ENDPOINT
 * (e.g. tcp/127.0.0.1:PORT) every instance gets telemetry.enabled = true,
 * telemetry.endpoint = ENDPOINT and telemetry.wait = 0 before fmi2ExitInitializationMode (the
 * variables of docs/telemetry.md "FMUs", looked up by name in modelDescription.xml), so each
 * opens its own Zenoh session. FMU_MEMORY_LOG=1 instantiates with loggingOn (the first six
 * messages go to stderr).
 *
 *   gcc -O2 -Wall -Wextra -o fmu_memory benches/peers/fmu_memory.c -ldl
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_min.h"
#include "fmu_files.h"

typedef fmi2Status (*SetBooleanT)(fmi2Component, const fmi2ValueReference *, size_t,
                                  const fmi2Boolean *);
typedef fmi2Status (*SetStringT)(fmi2Component, const fmi2ValueReference *, size_t,
                                 const fmi2String *);

static int quiet_logs = 0;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env; (void)cat;
    if (quiet_logs++ >= 6) return;
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s status %d] ", name, (int)st);
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
    va_end(ap);
}
static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};


/* The value reference of the ScalarVariable called `name`. */
static fmi2ValueReference vr_of(const char *xml, const char *name) {
    char key[128], vr[32];
    snprintf(key, sizeof key, "name=\"%s\"", name);
    const char *p = strstr(xml, key);
    if (!p) die("no variable", name);
    const char *start = p;
    while (start > xml && strncmp(start, "<ScalarVariable", 15) != 0) start--;
    const char *end = strchr(p, '>');
    if (!attr(start, end, "valueReference", vr, sizeof vr)) die("no valueReference for", name);
    return (fmi2ValueReference)strtoul(vr, NULL, 10);
}

/* kB of the /proc/self/status line `key` (VmRSS, RssAnon, RssFile, VmHWM). */
static long status_kb(const char *key) {
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    size_t n = strlen(key);
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, key, n) == 0 && line[n] == ':') kb = atol(line + n + 1);
    if (f) fclose(f);
    return kb;
}

typedef struct { long rss, anon, file; } Mem;
static Mem mem(void) { return (Mem){status_kb("VmRSS"), status_kb("RssAnon"), status_kb("RssFile")}; }
static void print_mem(const char *label, Mem m, int comma) {
    printf("\"%s\": {\"rss_kb\": %ld, \"anon_kb\": %ld, \"file_kb\": %ld}%s", label, m.rss, m.anon,
           m.file, comma ? ", " : "");
}

static int threads(void) {
    return (int)status_kb("Threads");
}

static void ok(fmi2Status st, const char *call) {
    if (st != fmi2OK) {
        fprintf(stderr, "fmu_memory: %s returned %d\n", call, (int)st);
        exit(2);
    }
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: fmu_memory DIR N [ENDPOINT]\n");
        return 2;
    }
    const char *dir = argv[1];
    long n = atol(argv[2]);
    const char *endpoint = argc > 3 ? argv[3] : NULL;
    char path[8192], guid[128], id[64];
    Mem before_load = mem();

    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = slurp(path);
    if (!attr(xml, NULL, "guid", guid, sizeof guid)) die("no guid in", path);
    if (!attr(strstr(xml, "<CoSimulation"), NULL, "modelIdentifier", id, sizeof id))
        die("no CoSimulation modelIdentifier in", path);
    fmi2ValueReference vr_enabled = 0, vr_endpoint = 0, vr_wait = 0;
    if (endpoint) {
        vr_enabled = vr_of(xml, "telemetry.enabled");
        vr_endpoint = vr_of(xml, "telemetry.endpoint");
        vr_wait = vr_of(xml, "telemetry.wait");
    }
    free(xml);

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("dlopen", dlerror());
#define SYM(T, name) T name##_ = (T)dlsym(lib, #name); if (!name##_) die("missing export", #name)
    SYM(fmi2InstantiateTYPE, fmi2Instantiate);
    SYM(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    SYM(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    SYM(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    SYM(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    SYM(fmi2SetRealTYPE, fmi2SetReal);
    SYM(fmi2DoStepTYPE, fmi2DoStep);
    SetBooleanT set_boolean = endpoint ? (SetBooleanT)dlsym(lib, "fmi2SetBoolean") : NULL;
    SetStringT set_string = endpoint ? (SetStringT)dlsym(lib, "fmi2SetString") : NULL;
    if (endpoint && (!set_boolean || !set_string)) die("missing export", "fmi2SetBoolean/String");
    Mem after_load = mem();

    char uri[8300];
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    fmi2Component *c = calloc((size_t)n, sizeof *c);
    Mem after_alloc = mem(); /* the host's own array of handles, before any instance */
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long i = 0; i < n; i++) {
        char name[32];
        snprintf(name, sizeof name, "m%ld", i);
        c[i] = fmi2Instantiate_(name, fmi2CoSimulation, guid, uri, &CALLBACKS, fmi2False,
                                getenv("FMU_MEMORY_LOG") ? fmi2True : fmi2False);
        if (!c[i]) die("fmi2Instantiate failed", name);
        ok(fmi2SetupExperiment_(c[i], fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
        ok(fmi2EnterInitializationMode_(c[i]), "fmi2EnterInitializationMode");
        if (endpoint) {
            fmi2Boolean on = fmi2True;
            double wait = 0.0;
            ok(set_boolean(c[i], &vr_enabled, 1, &on), "fmi2SetBoolean telemetry.enabled");
            ok(set_string(c[i], &vr_endpoint, 1, &endpoint), "fmi2SetString telemetry.endpoint");
            ok(fmi2SetReal_(c[i], &vr_wait, 1, &wait), "fmi2SetReal telemetry.wait");
        }
        ok(fmi2ExitInitializationMode_(c[i]), "fmi2ExitInitializationMode");
        ok(fmi2DoStep_(c[i], 0.0, 1e-3, fmi2True), "fmi2DoStep");
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    Mem after_instances = mem();
    int live_threads = threads();
    for (long i = 0; i < n; i++) fmi2FreeInstance_(c[i]);
    Mem after_free = mem();

    printf("{\"dir\": \"%s\", \"n\": %ld, \"telemetry\": %s, \"threads\": %d, "
           "\"instantiate_s\": %.3f, ",
           dir, n, endpoint ? "true" : "false", live_threads,
           (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    print_mem("before_dlopen", before_load, 1);
    print_mem("after_dlopen", after_load, 1);
    print_mem("after_host_array", after_alloc, 1);
    print_mem("after_instances", after_instances, 1);
    print_mem("after_free", after_free, 1);
    printf("\"per_instance_bytes\": %.0f, \"per_instance_anon_bytes\": %.0f}\n",
           1024.0 * (after_instances.rss - after_alloc.rss) / n,
           1024.0 * (after_instances.anon - after_alloc.anon) / n);
    free(c);
    return 0;
}
