/* The study's "LIPM ankle" and "LIPPFM ankle+hip" recovery maps as a plain C program: the peer
 * that `ipm study` is measured against (benches/run.sh, BENCHMARKS.md).
 *
 * The same grid (src/study/grid.rs: x0 = -0.2..0.2 step 0.02, xdot0 = -0.5..0.5 step 0.1, points
 * min + i step rounded to 1e-12), the same run (src/run.rs, run_case: RK4 at sim.dt with the input
 * held over each step, the monitor after each, stop at the first recovered or fallen instant or
 * after horizon/dt steps), the same controller (src/strategy/balance.rs: capture-point ankle law,
 * the flywheel's bang-bang with its braking look-ahead and landing CoP) and the same recovery and
 * fall criteria (Simulator::assess), with Table 1 defaults (src/params.rs).
 *
 *   study [REPS [lipm|lippfm]]   prints one JSON line per map (or only the one named) with the
 *                  recovered count, a 0/1 string of the grid in x0-major order (what ipm's runs.csv
 *                  lists) and the median seconds of REPS repetitions (default 5) of computing the
 *                  map, one thread. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Table 1 defaults and the parameters the paper leaves out (src/params.rs). */
static const double ZC = 0.45, G = 9.81, M_C = 7.0, M_LEG = 1.5 + 1.5 + 0.5;
static const double FOOT = 0.10, ANKLE_FROM_HEEL = 0.05, INERTIA = 0.08;
static const double TAU_MAX = 5.0, THETA_MAX = 0.6, K_DCM = 2.0, RETURN_OMEGA = 3.0;
static const double REST_TOL = 1e-3, DT = 1e-3, HORIZON = 10.0, Z_MIN = 0.40, Z_MAX = 0.50;

typedef struct {
    int hip;                 /* LIPPFM with the ankle+hip set; else LIPM with the ankle */
    double mass, omega, w2, cop_min, cop_max, centre, mg;
} Model;

typedef struct { double cop, tau; } Input;

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* xdd = omega^2 (x - p) - tau/(m L); theta_dd = tau / I_w (src/models/lippfm.rs; LIPM: tau = 0). */
static void deriv(const Model *m, const double *s, Input u, double *d) {
    d[0] = s[1];
    if (m->hip) {
        d[1] = m->w2 * (s[0] - u.cop) - u.tau / (m->mass * ZC) + 0.0 / m->mass;
        d[2] = s[3];
        d[3] = u.tau / INERTIA;
    } else {
        d[1] = m->w2 * (s[0] - u.cop) + 0.0 / m->mass;
    }
}

static void rk4(const Model *m, double *s, Input u, double h, int n) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    deriv(m, s, u, k1);
    for (int i = 0; i < n; i++) y[i] = s[i] + k1[i] * (0.5 * h);
    deriv(m, y, u, k2);
    for (int i = 0; i < n; i++) y[i] = s[i] + k2[i] * (0.5 * h);
    deriv(m, y, u, k3);
    for (int i = 0; i < n; i++) y[i] = s[i] + k3[i] * h;
    deriv(m, y, u, k4);
    for (int i = 0; i < n; i++) {
        double v = s[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (h / 6.0);
        s[i] = fabs(v) < 1e-150 ? 0.0 : v; /* run.rs FLUSH_BELOW */
    }
}

enum { FREE, BRAKE, STOP };

/* One-step look-ahead braking of a double integrator angle_dd = a0 + b u (balance.rs). */
static int limit_braking(double angle, double rate, double a0, double b, double desired,
                         double u_max, double limit, double dt, double *out) {
    double acc = a0 + b * desired;
    double rate1 = rate + acc * dt;
    double angle1 = angle + rate * dt + 0.5 * acc * dt * dt;
    *out = desired;
    if (rate1 == 0.0) return FREE;
    double dir = rate1 > 0.0 ? 1.0 : -1.0;
    double brake = -dir * u_max;
    double decel = -(a0 + b * brake) * dir;
    double room = limit * (1.0 - 1e-4) - dir * angle1;
    int must = decel <= 0.0 || room <= 0.0 || rate1 * rate1 / (2.0 * decel) >= room;
    if (!must) return FREE;
    double stop = (-rate / dt - a0) / b;
    if (fabs(stop) <= u_max && (stop - desired) * dir <= 0.0) {
        *out = stop;
        return STOP;
    }
    *out = brake;
    return BRAKE;
}

/* The capture-point controller; `bang` is its one memory (a flywheel bang-bang under way). */
static Input control(const Model *m, const double *s, int *bang) {
    double xi = s[0] + s[1] / m->omega;
    double c_star = xi + K_DCM * (xi - m->centre);
    Input u = {clampd(c_star, m->cop_min, m->cop_max), 0.0};
    if (!m->hip) return u;
    int emergency = xi > m->cop_max || xi < m->cop_min;
    double theta = s[2], rate = s[3];
    double a0 = 0.0 / INERTIA, b = 1.0 / INERTIA - a0; /* flywheel_accel of the LIPPFM */
    if (emergency && *bang == 0) *bang = xi > m->cop_max ? 1 : -1;
    double desired;
    if (*bang != 0) {
        desired = TAU_MAX * (double)*bang;
    } else {
        double w = RETURN_OMEGA;
        double tau = (-(w * w) * theta - 2.0 * w * rate - a0) / b;
        double margin = fmax(fmin(m->cop_max - xi, xi - m->cop_min), 0.0);
        double hold = fabs(a0 / b);
        desired = clampd(tau, -hold - 0.5 * margin * m->mg, hold + 0.5 * margin * m->mg);
    }
    int kind = limit_braking(theta, rate, a0, b, clampd(desired, -TAU_MAX, TAU_MAX), TAU_MAX,
                             THETA_MAX, DT, &u.tau);
    if (*bang != 0 && kind == STOP) *bang = 0;
    if (*bang != 0) {
        /* The rest of the bang-bang (BangProfile::remaining) and the CoP that lands the capture
         * point on the foot centre when it ends (cop_landing_at). */
        double dir = (double)*bang, alpha = b * TAU_MAX;
        double a = dir * theta, r = dir * rate, t1 = 0.0, t2 = 0.0;
        if (alpha > 0.0) {
            double r1 = sqrt(fmax(alpha * (THETA_MAX - a) + 0.5 * r * r, 0.0));
            if (r1 >= r) { t1 = (r1 - r) / alpha; t2 = r1 / alpha; }
            else { t1 = 0.0; t2 = fmax(r, 0.0) / alpha; }
        }
        double total = t1 + t2;
        if (total >= DT) {
            double shift = dir * TAU_MAX / m->mg;
            double e1 = exp(-m->omega * t1), e = exp(-m->omega * total);
            double i = shift * ((1.0 - e1) - (e1 - e));
            double grow = 1.0 / e;
            u.cop = clampd((grow * (xi - i) - m->centre) / (grow - 1.0), m->cop_min, m->cop_max);
            return u;
        }
    }
    u.cop = clampd(c_star - u.tau / m->mg, m->cop_min, m->cop_max);
    return u;
}

enum { RUNNING, RECOVERED, FALLEN };

/* Simulator::assess: fallen (latched) or recovered (static balance) now? */
static int assess(const Model *m, const double *s, Input applied) {
    double x = s[0], xd = s[1];
    double cmp = applied.cop + (m->hip ? applied.tau / (m->mass * G) : 0.0);
    double xi = x + xd / m->omega;
    double reach = 1e-9 + (m->hip ? TAU_MAX / (m->mass * G) : 0.0);
    int n = m->hip ? 4 : 2;
    for (int i = 0; i < n; i++)
        if (!isfinite(s[i])) return FALLEN;
    if (m->hip && fabs(s[2]) > THETA_MAX + 1e-7) return FALLEN;
    if (0.0 < (Z_MIN - ZC) - 1e-9 || 0.0 > (Z_MAX - ZC) + 1e-9) return FALLEN;
    if (xi > m->cop_max + reach || xi < m->cop_min - reach) return FALLEN;
    if (fabs(x - 0.5 * (m->cop_min + m->cop_max)) > 0.25 + 0.5 * FOOT) return FALLEN;
    int rest = fabs(xd) <= REST_TOL && fabs(x - cmp) <= REST_TOL / m->omega &&
               m->cop_min - 1e-12 <= xi && xi <= m->cop_max + 1e-12 && m->cop_min <= x &&
               x <= m->cop_max && (!m->hip || fabs(s[3]) <= REST_TOL);
    return rest ? RECOVERED : RUNNING;
}

static int run_case(const Model *m, double x0, double xd0) {
    double s[4] = {x0, xd0, 0.0, 0.0};
    int bang = 0, probe = 0;
    Input applied = control(m, s, &probe); /* Simulator::new: input_now(), memory not kept */
    int outcome = assess(m, s, applied);
    long max_steps = (long)ceil(HORIZON / DT);
    for (long k = 0; k <= max_steps && outcome == RUNNING; k++) {
        applied = control(m, s, &bang);
        rk4(m, s, applied, DT, m->hip ? 4 : 2);
        outcome = assess(m, s, applied);
    }
    return outcome;
}

/* Axis::points: min + i step, rounded to 1e-12, -0.0 cleaned. */
static int points(double lo, double hi, double step, double *out) {
    int n = (int)floor((hi - lo) / step + 1e-9);
    for (int i = 0; i <= n; i++) {
        double r = round((lo + i * step) * 1e12) / 1e12;
        out[i] = r == 0.0 ? 0.0 : r;
    }
    return n + 1;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    int reps = argc > 1 ? atoi(argv[1]) : 5;
    if (reps < 1) reps = 1;
    double xs[64], vs[64];
    int nx = points(-0.2, 0.2, 0.02, xs), nv = points(-0.5, 0.5, 0.1, vs);
    const char *only = argc > 2 ? argv[2] : "";
    for (int hip = 0; hip <= 1; hip++) {
        if ((strcmp(only, "lipm") == 0 && hip) || (strcmp(only, "lippfm") == 0 && !hip)) continue;
        Model m = {0};
        m.hip = hip;
        m.mass = M_C + M_LEG; /* lump_legs = 1 */
        m.omega = sqrt(G / ZC);
        m.w2 = G / ZC;
        m.cop_min = -ANKLE_FROM_HEEL;
        m.cop_max = FOOT - ANKLE_FROM_HEEL;
        m.centre = 0.5 * (m.cop_min + m.cop_max);
        m.mg = m.mass * G;
        char map[64 * 64 + 1];
        double *secs = malloc(sizeof(double) * reps);
        int recovered = 0;
        for (int r = 0; r < reps; r++) {
            double t0 = now();
            recovered = 0;
            for (int i = 0; i < nx; i++)
                for (int j = 0; j < nv; j++) {
                    int ok = run_case(&m, xs[i], vs[j]) == RECOVERED;
                    map[i * nv + j] = ok ? '1' : '0';
                    recovered += ok;
                }
            secs[r] = now() - t0;
        }
        map[nx * nv] = 0;
        qsort(secs, (size_t)reps, sizeof *secs, cmp_double);
        double med = reps % 2 ? secs[reps / 2] : 0.5 * (secs[reps / 2 - 1] + secs[reps / 2]);
        printf("{\"peer\": \"c\", \"map\": \"%s\", \"runs\": %d, \"recovered\": %d, "
               "\"seconds\": %.6g, \"reps\": %d, \"outcomes\": \"%s\"}\n",
               hip ? "lippfm ankle+hip" : "lipm ankle", nx * nv, recovered, med, reps, map);
        free(secs);
    }
    return 0;
}
