/* A minimal FMI 2.0 Co-Simulation unit for the master's failure tests (tests/cosim_hardening.rs):
 * it fails on purpose, saying why through the logger, as a real FMU does.
 *
 *   vr 0  y        output    Real     the unit's time after the last step
 *   vr 1  fail_at  parameter Integer  fmi2DoStep number (0-based) that returns fmi2Error; -1: never
 *   vr 2  u        input     Real     must not be negative (fmi2SetReal returns fmi2Error)
 *
 * No FMI headers needed: the types below are the ABI of fmi2FunctionTypes.h on LP64 Linux. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void (*step_finished)(void *, int);
    void *env;
} callbacks_t;

typedef struct {
    callbacks_t cb;
    char name[64];
    double time, u;
    int steps, fail_at;
} unit_t;

enum { OK = 0, ERROR = 3 };

static int fail(unit_t *c, const char *message) {
    c->cb.logger(c->cb.env, c->name, ERROR, "logStatusError", "%s", message);
    return ERROR;
}

void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources,
                      const callbacks_t *cb, int visible, int logging) {
    (void)type; (void)guid; (void)resources; (void)visible; (void)logging;
    unit_t *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->cb = *cb;
    strncpy(c->name, name, sizeof c->name - 1);
    c->fail_at = -1;
    return c;
}
void fmi2FreeInstance(void *c) { free(c); }
int fmi2SetupExperiment(void *v, int tol_defined, double tol, double start, int stop_defined,
                        double stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((unit_t *)v)->time = start;
    return OK;
}
int fmi2EnterInitializationMode(void *v) { (void)v; return OK; }
int fmi2ExitInitializationMode(void *v) { (void)v; return OK; }
int fmi2Terminate(void *v) { (void)v; return OK; }

int fmi2DoStep(void *v, double t, double h, int no_prior) {
    (void)no_prior;
    unit_t *c = v;
    if (c->steps == c->fail_at) {
        char message[160];
        snprintf(message, sizeof message, "injected failure at step %d (t = %g s)", c->steps, t);
        return fail(c, message);
    }
    c->steps++;
    c->time = t + h;
    return OK;
}

int fmi2GetReal(void *v, const unsigned *vr, size_t n, double *out) {
    unit_t *c = v;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) out[i] = c->time;
        else if (vr[i] == 2) out[i] = c->u;
        else return fail(c, "fmi2GetReal: unknown value reference");
    }
    return OK;
}
int fmi2SetReal(void *v, const unsigned *vr, size_t n, const double *in) {
    unit_t *c = v;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 2) return fail(c, "fmi2SetReal: only u (vr 2) can be set");
        if (!(in[i] >= 0)) {
            char message[160];
            snprintf(message, sizeof message, "u = %g must not be negative", in[i]);
            return fail(c, message);
        }
        c->u = in[i];
    }
    return OK;
}
int fmi2GetInteger(void *v, const unsigned *vr, size_t n, int *out) {
    unit_t *c = v;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 1) return fail(c, "fmi2GetInteger: unknown value reference");
        out[i] = c->fail_at;
    }
    return OK;
}
int fmi2SetInteger(void *v, const unsigned *vr, size_t n, const int *in) {
    unit_t *c = v;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 1) return fail(c, "fmi2SetInteger: unknown value reference");
        c->fail_at = in[i];
    }
    return OK;
}
int fmi2GetBoolean(void *v, const unsigned *vr, size_t n, int *out) {
    (void)vr; (void)n; (void)out;
    return fail(v, "fmi2GetBoolean: no Boolean variables");
}
int fmi2SetBoolean(void *v, const unsigned *vr, size_t n, const int *in) {
    (void)vr; (void)n; (void)in;
    return fail(v, "fmi2SetBoolean: no Boolean variables");
}
int fmi2SetString(void *v, const unsigned *vr, size_t n, const char *const *in) {
    (void)vr; (void)n; (void)in;
    return fail(v, "fmi2SetString: no String variables");
}
