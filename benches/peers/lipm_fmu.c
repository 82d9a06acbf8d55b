/* A hand-written FMI 2.0 Co-Simulation FMU of the LIPM with the ankle strategy: the peer that
 * `ipm`'s LIPM.fmu is measured against (benches/run.sh, BENCHMARKS.md).
 *
 * It does what our unit does per step, written the way a C programmer would, so that the time
 * ratio says what our layers cost and nothing else:
 * - the same physics (src/models/lipm.rs): xdd = g/zc (x - p) + F/m, m = m_c + one leg;
 * - the same classical RK4 (src/integrate.rs) with the input held over each internal step of
 *   sim.dt, split_interval's whole steps plus one partial step, and the subnormal flush of
 *   src/run.rs (FLUSH_BELOW);
 * - the same controller (src/strategy/balance.rs, ankle set): p = clamp(xi + k (xi - centre))
 *   evaluated from the state at the start of every internal step (as Simulator::step does; the
 *   four RK4 stages of that step share it, zero-order hold);
 * - the same recovery monitor after every internal step (src/run.rs, Simulator::assess), so the
 *   `recovered`/`fallen` outputs and stop_on_fall behave the same;
 * - the same variables and value references as LIPM.fmu (src/unit/model/table.rs), so a host
 *   drives both with the same calls, and the same arithmetic in the same order, so both give the
 *   same numbers (benches/peers/fmu_host.c checks 1e-12; they agree bit for bit).
 * Expressions keep the Rust evaluation order on purpose; build with -ffp-contract=off so gcc
 * never fuses a multiply-add Rust does not fuse. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "fmi2_min.h"

#define EXPORT __attribute__((visibility("default")))
#define GUID "{5e1c1b0a-7c1d-4c59-9a55-1c0b4e3c2a11}"

/* ---- Parameters: src/params.rs, PARAMS order (value references 0..27). ---- */
enum {
    P_M_C, P_M_THIGH, P_M_SHIN, P_M_FOOT, P_LUMP_LEGS, P_ZC, P_Z_MIN, P_Z_MAX, P_L0, P_L_THIGH,
    P_L_SHIN, P_FOOT_LENGTH, P_ANKLE_FROM_HEEL, P_FOOT_WIDTH, P_FLYWHEEL_INERTIA, P_PENDULUM_COM,
    P_PENDULUM_INERTIA, P_SWING_LIFT, P_SWING_FOOT_X, P_G, P_TAU_MAX, P_THETA_MAX, P_ZDD_MAX,
    P_K_DCM, P_RETURN_OMEGA, P_REST_TOL, P_DT, P_HORIZON, NP
};
typedef struct { const char *name; double def, min; int exclusive; double max; } Spec;
static const Spec SPECS[NP] = {
    {"robot.m_c", 7.0, 0, 1, 1e4}, {"robot.m_thigh", 1.5, 0, 0, 1e4},
    {"robot.m_shin", 1.5, 0, 0, 1e4}, {"robot.m_foot", 0.5, 0, 0, 1e4},
    {"robot.lump_legs", 1.0, 0, 0, 1.0}, {"robot.zc", 0.45, 0, 1, 10},
    {"robot.z_min", 0.40, 0, 1, 10}, {"robot.z_max", 0.50, 0, 1, 10},
    {"robot.l0", 0.50, 0, 1, 10}, {"robot.l_thigh", 0.28, 0, 1, 10},
    {"robot.l_shin", 0.28, 0, 1, 10}, {"robot.foot_length", 0.10, 0, 1, 10},
    {"robot.ankle_from_heel", 0.05, 0, 0, 10}, {"robot.foot_width", 0.06, 0, 1, 10},
    {"robot.flywheel_inertia", 0.08, 0, 1, 1e3}, {"robot.pendulum_com", 0.25, 0, 0, 10},
    {"robot.pendulum_inertia", 0.2916666666666667, 0, 0, 1e3},
    {"robot.swing_lift", 0.05, 0, 0, 10}, {"robot.swing_foot_x", 0.0, -10, 0, 10},
    {"robot.g", 9.81, 0, 1, 100}, {"limits.tau_max", 5.0, 0, 0, 1e4},
    {"limits.theta_max", 0.6, 0, 0, 3.1}, {"limits.zdd_max", 0.07, 0, 0, 100},
    {"control.k_dcm", 2.0, 0, 1, 1e3}, {"control.return_omega", 3.0, 0, 1, 1e3},
    {"control.rest_tol", 1e-3, 0, 1, 1.0}, {"sim.dt", 1e-3, 1e-6, 0, 0.1},
    {"sim.horizon", 10.0, 0, 1, 1e4},
};
/* Other value references (src/unit/model/table.rs). */
enum { VR_X0 = NP, VR_XD0 = NP + 1, VR_COP = 100, VR_PUSH = 103, VR_ANCHOR = 104,
       VR_OUT = 200, VR_STATE = 300 };
enum { B_STOP_ON_FALL = 0, B_RECOVERED = 1, B_FALLEN = 2 };
enum { CTRL_NONE, CTRL_ANKLE, CTRL_EXTERNAL };
enum { RUNNING, RECOVERED, FALLEN };
enum { NOT_FINITE = 1, HEIGHT_RANGE, CP_BEYOND_REACH, COM_FAR };
enum { M_INSTANTIATED, M_INIT, M_STEP_COMPLETE, M_STEP_FAILED, M_TERMINATED };

/* The running simulation (Rust: Simulator); plain data so FMU states are a memcpy. */
typedef struct {
    double s[2];              /* x, xdot relative to the ankle */
    double t0;                /* time origin of the step counter */
    uint64_t steps;           /* internal steps since t0 */
    double cop_ext, push;     /* external inputs, CoP relative to the ankle */
    double applied_cop;       /* CoP applied during the last step */
    int outcome, reason, at_rest;
    double outcome_time, peak_cop;
    /* constants of the run, from the parameters */
    double dt, w2, omega, mass, k, cop_min, cop_max, lo, hi, centre, foot_centre, rest_tol,
        z_lo, z_hi, far;
    int control;
} Sim;

typedef struct {
    double p[NP], x0, xd0, cop_in, push_in, anchor;
    int control, stop_on_fall;
    int machine, initialized, terminated, has_stop;
    double start_time, stop_time, time;
    int moved;              /* moved_from set since the last step */
    double moved_anchor, moved_s[2];
    Sim sim;
} Data;

typedef struct {
    Data d;
    fmi2CallbackFunctions cb;
    char name[128];
} Instance;

static void logmsg(Instance *in, fmi2Status st, const char *fmt, ...) {
    if (!in->cb.logger) return;
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    in->cb.logger(in->cb.componentEnvironment, in->name, st, "logStatusError", "%s", buf);
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* ---- The controller and the model (src/strategy/balance.rs, src/models/lipm.rs). ---- */
static double cop_now(const Sim *m) {
    if (m->control == CTRL_EXTERNAL) return clampd(m->cop_ext, m->cop_min, m->cop_max);
    double xi = m->s[0] + m->s[1] / m->omega;
    double c_star = xi + m->k * (xi - m->centre);
    return clampd(c_star, m->lo, m->hi);
}

static void rk4(Sim *m, double cop, double h) {
    const double *s = m->s;
    double f = m->push / m->mass; /* a division, as in Rust: x * (1/m) can differ in the last bit */
    double k1[2], k2[2], k3[2], k4[2], y[2];
#define DERIV(out, st) (out)[0] = (st)[1]; (out)[1] = m->w2 * ((st)[0] - cop) + f
    DERIV(k1, s);
    y[0] = s[0] + k1[0] * (0.5 * h); y[1] = s[1] + k1[1] * (0.5 * h);
    DERIV(k2, y);
    y[0] = s[0] + k2[0] * (0.5 * h); y[1] = s[1] + k2[1] * (0.5 * h);
    DERIV(k3, y);
    y[0] = s[0] + k3[0] * h; y[1] = s[1] + k3[1] * h;
    DERIV(k4, y);
#undef DERIV
    for (int i = 0; i < 2; i++) {
        double v = s[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (h / 6.0);
        m->s[i] = fabs(v) < 1e-150 ? 0.0 : v; /* keeps a decaying run out of subnormals */
    }
}

static double sim_time(const Sim *m) { return m->t0 + (double)m->steps * m->dt; }

/* Recovery monitor (Simulator::assess) for the LIPM: no flywheel, no height state. */
static void assess(Sim *m) {
    double x = m->s[0], xd = m->s[1], cmp = m->applied_cop;
    double xi = x + xd / m->omega;
    const double reach = 1e-9; /* linear model, no hip or height actuator */
    int fall = 0;
    if (!isfinite(m->s[0]) || !isfinite(m->s[1])) fall = NOT_FINITE;
    else if (0.0 < m->z_lo - 1e-9 || 0.0 > m->z_hi + 1e-9) fall = HEIGHT_RANGE;
    else if (xi > m->hi + reach || xi < m->lo - reach) fall = CP_BEYOND_REACH;
    else if (fabs(x - m->foot_centre) > m->far) fall = COM_FAR;
    if (fall) {
        m->at_rest = 0;
        if (m->outcome != FALLEN) {
            m->outcome = FALLEN;
            m->outcome_time = sim_time(m);
            m->reason = fall;
        }
        return;
    }
    double tol = m->rest_tol;
    int rest = fabs(xd) <= tol && fabs(x - cmp) <= tol / m->omega && m->lo - 1e-12 <= xi &&
               xi <= m->hi + 1e-12 && m->cop_min <= x && x <= m->cop_max;
    m->at_rest = rest && m->outcome != FALLEN;
    if (m->at_rest && m->outcome == RUNNING) {
        m->outcome = RECOVERED;
        m->outcome_time = sim_time(m);
    }
}

static void step(Sim *m, double h) {
    double cop = cop_now(m);
    if (fabs(cop) > m->peak_cop) m->peak_cop = fabs(cop);
    m->applied_cop = cop;
    rk4(m, cop, h);
}

/* Whole internal steps plus at most one partial step ending exactly at t + h (split_interval). */
static void advance(Sim *m, double h) {
    double end = sim_time(m) + h;
    uint64_t whole = 0;
    double rest = 0.0;
    double k = h / m->dt, nearest = round(k);
    if (fabs(k - nearest) <= 1e-9 * (nearest > 1.0 ? nearest : 1.0)) {
        whole = (uint64_t)nearest;
    } else {
        double w = floor(k);
        whole = (uint64_t)w;
        rest = h - w * m->dt;
    }
    for (uint64_t i = 0; i < whole; i++) {
        step(m, m->dt);
        m->steps++;
        assess(m);
    }
    if (rest > 0.0) {
        step(m, rest);
        m->t0 = end;
        m->steps = 0;
        assess(m);
    }
}

/* ---- Set-up (Params::validate, Simulator::new). ---- */
static const char *check_params(const double *p) {
    static char why[160];
    for (int i = 0; i < NP; i++) {
        double v = p[i];
        int low = SPECS[i].exclusive ? v > SPECS[i].min : v >= SPECS[i].min;
        if (!isfinite(v) || !low || v > SPECS[i].max) {
            snprintf(why, sizeof why, "parameter %s = %g is out of range", SPECS[i].name, v);
            return why;
        }
    }
    if (!(p[P_Z_MIN] <= p[P_ZC] && p[P_ZC] <= p[P_Z_MAX])) return "z_min <= zc <= z_max fails";
    if (p[P_ANKLE_FROM_HEEL] > p[P_FOOT_LENGTH]) return "ankle_from_heel exceeds foot_length";
    if (p[P_PENDULUM_COM] > p[P_L0]) return "pendulum_com exceeds l0";
    if (p[P_SWING_LIFT] >= p[P_ZC]) return "swing_lift must be below zc";
    if (hypot(p[P_ZC] - p[P_SWING_LIFT], p[P_SWING_FOOT_X]) > p[P_L_THIGH] + p[P_L_SHIN])
        return "the held swing ankle is beyond the leg length";
    if (p[P_FOOT_LENGTH] > fmin(p[P_L0], p[P_ZC])) return "foot_length longer than the pendulum";
    return NULL;
}

static const char *build_sim(const Data *d, Sim *m) {
    const double *p = d->p;
    const char *why = check_params(p);
    if (why) return why;
    if (!isfinite(d->x0) || !isfinite(d->xd0) || !isfinite(d->start_time))
        return "initial condition not finite";
    memset(m, 0, sizeof *m);
    double mass = p[P_M_C];
    if (p[P_LUMP_LEGS] >= 0.5) mass = p[P_M_C] + (p[P_M_THIGH] + p[P_M_SHIN] + p[P_M_FOOT]);
    m->control = d->control;
    m->dt = p[P_DT];
    m->w2 = p[P_G] / p[P_ZC];
    m->omega = sqrt(p[P_G] / p[P_ZC]);
    m->mass = mass;
    m->k = p[P_K_DCM];
    m->cop_min = -p[P_ANKLE_FROM_HEEL];
    m->cop_max = p[P_FOOT_LENGTH] - p[P_ANKLE_FROM_HEEL];
    /* holdable(): the foot with the ankle (also what External assesses against), else 0. */
    m->lo = d->control == CTRL_NONE ? 0.0 : m->cop_min;
    m->hi = d->control == CTRL_NONE ? 0.0 : m->cop_max;
    m->centre = 0.5 * (m->lo + m->hi);
    m->foot_centre = 0.5 * (m->cop_min + m->cop_max);
    m->far = 0.25 + 0.5 * p[P_FOOT_LENGTH];
    m->rest_tol = p[P_REST_TOL];
    m->z_lo = p[P_Z_MIN] - p[P_ZC];
    m->z_hi = p[P_Z_MAX] - p[P_ZC];
    m->s[0] = d->x0;
    m->s[1] = d->xd0;
    m->t0 = d->start_time;
    m->outcome = RUNNING;
    m->cop_ext = d->cop_in - d->anchor;
    m->push = d->push_in;
    m->applied_cop = cop_now(m);
    assess(m);
    return NULL;
}

static double world(double anchor, double x) { return anchor == 0.0 ? x : anchor + x; }

/* The outputs now: the controller at the current state, as Simulator::sample computes them. */
static int output(const Data *d, const Sim *m, fmi2ValueReference vr, double *v) {
    double x = m->s[0], xd = m->s[1], cop = cop_now(m), a = d->anchor;
    switch (vr) {
    case VR_OUT + 0: *v = world(a, x); return 1;
    case VR_OUT + 1: *v = xd; return 1;
    case VR_OUT + 2: *v = d->p[P_ZC]; return 1;
    case VR_OUT + 3: *v = 0.0; return 1;
    case VR_OUT + 4: case VR_OUT + 6: case VR_OUT + 9: *v = world(a, cop); return 1;
    case VR_OUT + 5: *v = world(a, x + xd / m->omega); return 1;
    case VR_STATE + 0: *v = x; return 1;
    case VR_STATE + 1: *v = xd; return 1;
    default: return 0;
    }
}

static void set_defaults(Data *d) {
    memset(d, 0, sizeof *d);
    for (int i = 0; i < NP; i++) d->p[i] = SPECS[i].def;
    d->x0 = 0.0;
    d->xd0 = 0.15; /* default_xd0: the ankle-only default push */
    d->control = CTRL_ANKLE;
    d->machine = M_INSTANTIATED;
}

/* ---- The FMI functions. ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String cats[]) {
    (void)on; (void)n; (void)cats;
    return c ? fmi2OK : fmi2Error;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *cb,
                                     fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (!name || !name[0] || type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0)
        return NULL;
    Instance *in = calloc(1, sizeof *in);
    if (!in) return NULL;
    if (cb) in->cb = *cb;
    snprintf(in->name, sizeof in->name, "%s", name);
    set_defaults(&in->d);
    return in;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol;
    Instance *in = c;
    if (!in || in->d.machine != M_INSTANTIATED || !isfinite(start)) return fmi2Error;
    in->d.start_time = start;
    in->d.has_stop = stop_defined;
    in->d.stop_time = stop;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *in = c;
    if (!in || in->d.machine != M_INSTANTIATED) return fmi2Error;
    in->d.machine = M_INIT;
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *in = c;
    if (!in || in->d.machine != M_INIT) return fmi2Error;
    const char *why = build_sim(&in->d, &in->d.sim);
    if (why) {
        logmsg(in, fmi2Error, "fmi2ExitInitializationMode: %s", why);
        return fmi2Error;
    }
    in->d.initialized = 1;
    in->d.time = in->d.start_time;
    in->d.machine = M_STEP_COMPLETE;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *in = c;
    if (!in || (in->d.machine != M_STEP_COMPLETE && in->d.machine != M_STEP_FAILED))
        return fmi2Error;
    in->d.machine = M_TERMINATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Instance *in = c;
    if (!in) return fmi2Error;
    set_defaults(&in->d);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              fmi2Real v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    Data *d = &in->d;
    Sim scratch;
    const Sim *m = &d->sim;
    if (!d->initialized) {
        /* In Initialization Mode outputs are those of the run the values set so far start. */
        int wants_output = 0;
        for (size_t i = 0; i < n; i++) wants_output |= vr[i] >= VR_OUT;
        if (wants_output) {
            if (d->machine != M_INIT || build_sim(d, &scratch)) return fmi2Error;
            m = &scratch;
        }
    }
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        if (r < NP) v[i] = d->p[r];
        else if (r == VR_X0) v[i] = d->x0;
        else if (r == VR_XD0) v[i] = d->xd0;
        else if (r == VR_COP) v[i] = d->cop_in;
        else if (r == VR_PUSH) v[i] = d->push_in;
        else if (r == VR_ANCHOR) v[i] = d->anchor;
        else if (!output(d, m, r, &v[i])) {
            logmsg(in, fmi2Error, "fmi2GetReal: no Real variable has value reference %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* input.anchor: re-express the state about the new pivot, COM position and velocity kept,
 * always from the state the step started from (ModelUnit::move_anchor). */
static void move_anchor(Data *d, double anchor) {
    double old = d->anchor;
    d->anchor = anchor;
    if (anchor == old || !d->initialized) return;
    if (!d->moved) {
        d->moved = 1;
        d->moved_anchor = old;
        d->moved_s[0] = d->sim.s[0];
        d->moved_s[1] = d->sim.s[1];
    }
    if (anchor == d->moved_anchor) {
        d->sim.s[0] = d->moved_s[0];
        d->sim.s[1] = d->moved_s[1];
        return;
    }
    d->sim.s[0] = d->moved_s[0] + d->moved_anchor - anchor;
    d->sim.s[1] = d->moved_s[1];
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    Data *d = &in->d;
    int before_init = d->machine == M_INSTANTIATED || d->machine == M_INIT;
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        double x = v[i];
        if (r < NP + 2) {
            if (!before_init) return fmi2Error; /* fixed parameters */
            if (r < NP) {
                int low = SPECS[r].exclusive ? x > SPECS[r].min : x >= SPECS[r].min;
                if (!isfinite(x) || !low || x > SPECS[r].max) {
                    logmsg(in, fmi2Error, "%s = %g is out of range", SPECS[r].name, x);
                    return fmi2Error;
                }
                d->p[r] = x;
            } else {
                if (!isfinite(x) || x < -0.5 || x > 0.5) return fmi2Error;
                if (r == VR_X0) d->x0 = x; else d->xd0 = x;
            }
        } else if (r == VR_COP || r == VR_PUSH || r == VR_ANCHOR) {
            if (!isfinite(x)) {
                logmsg(in, fmi2Error, "input %u = %g is not a finite number", r, x);
                return fmi2Error;
            }
            if (r == VR_COP) d->cop_in = x;
            else if (r == VR_PUSH) d->push_in = x;
            else move_anchor(d, x);
            d->sim.cop_ext = d->cop_in - d->anchor;
            d->sim.push = d->push_in;
        } else {
            logmsg(in, fmi2Error, "fmi2SetReal: no settable Real has value reference %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)no_prior;
    Instance *in = c;
    if (!in) return fmi2Error;
    Data *d = &in->d;
    if (d->machine != M_STEP_COMPLETE || !(isfinite(h) && h > 0.0)) return fmi2Error;
    double expected = d->time;
    if (!isfinite(t) || !(fabs(t - expected) <= 1e-12 + 1e-9 * fmax(fabs(t), fabs(expected)))) {
        logmsg(in, fmi2Error, "fmi2DoStep: t = %.17g does not match %.17g", t, expected);
        return fmi2Error;
    }
    double end = t + h;
    if (d->has_stop && end > d->stop_time &&
        !(fabs(end - d->stop_time) <= 1e-12 + 1e-9 * fmax(fabs(end), fabs(d->stop_time))))
        return fmi2Error;
    Sim *m = &d->sim;
    d->moved = 0;
    if (m->outcome == FALLEN && (d->stop_on_fall || m->reason == NOT_FINITE)) {
        d->terminated = 1;
        d->machine = M_STEP_FAILED;
        return fmi2Discard;
    }
    Sim before = *m;
    advance(m, h);
    if (before.outcome != FALLEN && m->outcome == FALLEN &&
        (d->stop_on_fall || m->reason == NOT_FINITE)) {
        /* The run ends at the fall: replay whole steps up to it. */
        double fall_time = m->outcome_time;
        if (fall_time < sim_time(m)) {
            double n = round((fall_time - sim_time(&before)) / before.dt);
            uint64_t steps = n > 0.0 ? (uint64_t)n : 0;
            *m = before;
            for (uint64_t i = 0; i < steps; i++) advance(m, m->dt);
        }
        d->time = t + (sim_time(m) - sim_time(&before));
        d->terminated = 1;
        d->machine = M_STEP_FAILED;
        return fmi2Discard;
    }
    d->time = end;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        const Sim *m = &in->d.sim;
        if (vr[i] == B_STOP_ON_FALL) v[i] = in->d.stop_on_fall;
        else if (vr[i] == B_RECOVERED) v[i] = in->d.initialized && m->at_rest;
        else if (vr[i] == B_FALLEN) v[i] = in->d.initialized && m->outcome == FALLEN;
        else return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    if (in->d.machine != M_INSTANTIATED && in->d.machine != M_INIT) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != B_STOP_ON_FALL) return fmi2Error;
        in->d.stop_on_fall = v[i] != fmi2False;
    }
    return fmi2OK;
}

static const char *CONTROL_NAMES[] = {"none", "ankle", "external"};

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = CONTROL_NAMES[in->d.control];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String v[]) {
    Instance *in = c;
    if (!in || (n && (!vr || !v))) return fmi2Error;
    if (in->d.machine != M_INSTANTIATED && in->d.machine != M_INIT) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0 || !v[i]) return fmi2Error;
        char buf[32];
        const char *s = v[i];
        while (*s == ' ') s++;
        snprintf(buf, sizeof buf, "%s", s);
        for (size_t j = strlen(buf); j > 0 && buf[j - 1] == ' '; j--) buf[j - 1] = 0;
        int found = -1;
        for (int k = 0; k < 3; k++)
            if (strcasecmp(buf, CONTROL_NAMES[k]) == 0) found = k;
        if (found < 0) {
            logmsg(in, fmi2Error, "strategy \"%s\": the LIPM has none, ankle or external", v[i]);
            return fmi2Error;
        }
        in->d.control = found;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer v[]) {
    (void)vr; (void)v;
    return c && n == 0 ? fmi2OK : fmi2Error; /* no Integer variables */
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer v[]) {
    (void)vr; (void)v;
    return c && n == 0 ? fmi2OK : fmi2Error;
}

/* FMU states: the instance data is plain, so a state is a copy (not serializable). */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *in = c;
    if (!in || !state) return fmi2Error;
    Data *copy = *state ? *state : malloc(sizeof *copy);
    if (!copy) return fmi2Error;
    *copy = in->d;
    *state = copy;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *in = c;
    if (!in || !state) return fmi2Error;
    in->d = *(Data *)state;
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (!c || !state) return fmi2Error;
    free(*state);
    *state = NULL;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n;
    return fmi2Error;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                        size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return fmi2Error;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                               size_t nu, const fmi2ValueReference z[],
                                               size_t nz, const fmi2Real dv[], fmi2Real df[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)df;
    return fmi2Error;
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer o[],
                                              const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    (void)c;
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, fmi2StatusKind k, fmi2Real *v) {
    Instance *in = c;
    if (!in || !v || k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = in->d.time;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, fmi2StatusKind k, fmi2Boolean *v) {
    Instance *in = c;
    if (!in || !v || k != fmi2Terminated) return fmi2Discard;
    *v = in->d.terminated;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
