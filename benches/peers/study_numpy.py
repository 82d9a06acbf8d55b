"""The study's "LIPM ankle" and "LIPPFM ankle+hip" recovery maps in numpy/scipy: the peers a Python
user would write instead of `ipm study` (benches/run.sh, BENCHMARKS.md).

Same grid, run, controller and criteria as src/study, src/run.rs and src/strategy/balance.rs
(see benches/peers/study.c, the plain C peer, for the line-by-line mapping): the controller is
sampled every sim.dt = 1 ms and held over the step (zero-order hold), the monitor looks after each
step. Every grid point of a map advances together, as one array:

- ``rk4``: the same fixed-step classical RK4 as ours, vectorised over all points at once;
- ``rk45``: ``scipy.integrate.solve_ivp(method="RK45")`` over each 1 ms control interval, all
  running points as one system (rtol 1e-10, atol 1e-12, so it follows the exact solution as
  closely as our RK4 does; a call per point and interval would make 231 times as many calls).

Points leave the arrays once recovered or fallen. Prints one JSON line per map like study.c:
recovered count, the 0/1 outcomes in x0-major order, median seconds over the repetitions.

    python study_numpy.py --method rk4|rk45 [--reps N] [--points X0:V0,X0:V0,...]

--points runs only those grid points (a quick run); their outcomes are printed in that order.
"""

import argparse
import json
import statistics
import time

import numpy as np

ZC, G, M = 0.45, 9.81, 7.0 + 1.5 + 1.5 + 0.5
FOOT, ANKLE_FROM_HEEL, INERTIA = 0.10, 0.05, 0.08
TAU_MAX, THETA_MAX, K_DCM, RETURN_OMEGA = 5.0, 0.6, 2.0, 3.0
REST_TOL, DT, HORIZON, Z_MIN, Z_MAX = 1e-3, 1e-3, 10.0, 0.40, 0.50
OMEGA, W2, MG = np.sqrt(G / ZC), G / ZC, M * G
COP_MIN, COP_MAX = -ANKLE_FROM_HEEL, FOOT - ANKLE_FROM_HEEL
CENTRE = 0.5 * (COP_MIN + COP_MAX)
RUNNING, RECOVERED, FALLEN = 0, 1, 2


def axis(lo, hi, step):
    """src/study/grid.rs Axis::points: lo + i step, rounded to 1e-12, -0.0 cleaned."""
    n = int(np.floor((hi - lo) / step + 1e-9))
    pts = [round((lo + i * step) * 1e12) / 1e12 for i in range(n + 1)]
    return [0.0 if p == 0.0 else p for p in pts]


def derivative(s, cop, tau, hip):
    d = np.empty_like(s)
    d[:, 0] = s[:, 1]
    if hip:
        d[:, 1] = W2 * (s[:, 0] - cop) - tau / (M * ZC)
        d[:, 2] = s[:, 3]
        d[:, 3] = tau / INERTIA
    else:
        d[:, 1] = W2 * (s[:, 0] - cop)
    return d


def rk4(s, cop, tau, hip, h=DT):
    k1 = derivative(s, cop, tau, hip)
    k2 = derivative(s + k1 * (0.5 * h), cop, tau, hip)
    k3 = derivative(s + k2 * (0.5 * h), cop, tau, hip)
    k4 = derivative(s + k3 * h, cop, tau, hip)
    return s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)


def rk45(s, cop, tau, hip, h=DT):
    from scipy.integrate import solve_ivp

    n, width = s.shape

    def fun(_t, y):
        return derivative(y.reshape(n, width), cop, tau, hip).ravel()

    sol = solve_ivp(fun, (0.0, h), s.ravel(), method="RK45", rtol=1e-10, atol=1e-12)
    return sol.y[:, -1].reshape(n, width)


def limit_braking(angle, rate, a0, b, desired, u_max, limit, dt):
    """balance.rs limit_braking, elementwise: (torque, stopped)."""
    acc = a0 + b * desired
    rate1 = rate + acc * dt
    angle1 = angle + rate * dt + 0.5 * acc * dt * dt
    direction = np.where(rate1 > 0.0, 1.0, -1.0)
    brake = -direction * u_max
    decel = -(a0 + b * brake) * direction
    room = limit * (1.0 - 1e-4) - direction * angle1
    with np.errstate(divide="ignore", invalid="ignore"):
        must = (decel <= 0.0) | (room <= 0.0) | (rate1 * rate1 / (2.0 * decel) >= room)
    must &= rate1 != 0.0
    stop = (-rate / dt - a0) / b
    use_stop = must & (np.abs(stop) <= u_max) & ((stop - desired) * direction <= 0.0)
    torque = np.where(must, np.where(use_stop, stop, brake), desired)
    return torque, use_stop


def control(s, bang, hip):
    """The capture-point controller; returns (cop, tau, bang after this input)."""
    xi = s[:, 0] + s[:, 1] / OMEGA
    c_star = xi + K_DCM * (xi - CENTRE)
    cop = np.clip(c_star, COP_MIN, COP_MAX)
    if not hip:
        return cop, np.zeros_like(cop), bang
    theta, rate = s[:, 2], s[:, 3]
    a0, b = 0.0 / INERTIA, 1.0 / INERTIA - 0.0 / INERTIA
    emergency = (xi > COP_MAX) | (xi < COP_MIN)
    bang = np.where(emergency & (bang == 0), np.where(xi > COP_MAX, 1, -1), bang)
    w = RETURN_OMEGA
    servo = (-(w * w) * theta - 2.0 * w * rate - a0) / b
    margin = np.maximum(np.minimum(COP_MAX - xi, xi - COP_MIN), 0.0)
    hold = abs(a0 / b)
    servo = np.clip(servo, -hold - 0.5 * margin * MG, hold + 0.5 * margin * MG)
    desired = np.where(bang != 0, TAU_MAX * bang, servo)
    tau, stopped = limit_braking(theta, rate, a0, b, np.clip(desired, -TAU_MAX, TAU_MAX),
                                 TAU_MAX, THETA_MAX, DT)
    bang = np.where((bang != 0) & stopped, 0, bang)
    # The rest of the bang-bang and the CoP landing the capture point on the foot centre.
    d = bang.astype(float)
    alpha = b * TAU_MAX
    a, r = d * theta, d * rate
    r1 = np.sqrt(np.maximum(alpha * (THETA_MAX - a) + 0.5 * r * r, 0.0))
    t1 = np.where(r1 >= r, (r1 - r) / alpha, 0.0)
    t2 = np.where(r1 >= r, r1 / alpha, np.maximum(r, 0.0) / alpha)
    total = t1 + t2
    shift = d * TAU_MAX / MG
    e1, e = np.exp(-OMEGA * t1), np.exp(-OMEGA * total)
    i = shift * ((1.0 - e1) - (e1 - e))
    grow = 1.0 / e
    with np.errstate(divide="ignore", invalid="ignore"):
        landing = (grow * (xi - i) - CENTRE) / (grow - 1.0)
    use_landing = (bang != 0) & (total >= DT)
    cop = np.where(use_landing, np.clip(landing, COP_MIN, COP_MAX),
                   np.clip(c_star - tau / MG, COP_MIN, COP_MAX))
    return cop, tau, bang


def assess(s, cop, tau, hip):
    """Simulator::assess: RUNNING, RECOVERED or FALLEN per point."""
    x, xd = s[:, 0], s[:, 1]
    cmp = cop + tau / (M * G) if hip else cop
    xi = x + xd / OMEGA
    reach = 1e-9 + (TAU_MAX / (M * G) if hip else 0.0)
    fallen = ~np.isfinite(s).all(axis=1)
    if hip:
        fallen |= np.abs(s[:, 2]) > THETA_MAX + 1e-7
    if 0.0 < (Z_MIN - ZC) - 1e-9 or 0.0 > (Z_MAX - ZC) + 1e-9:
        fallen[:] = True
    fallen |= (xi > COP_MAX + reach) | (xi < COP_MIN - reach)
    fallen |= np.abs(x - 0.5 * (COP_MIN + COP_MAX)) > 0.25 + 0.5 * FOOT
    rest = ((np.abs(xd) <= REST_TOL) & (np.abs(x - cmp) <= REST_TOL / OMEGA)
            & (COP_MIN - 1e-12 <= xi) & (xi <= COP_MAX + 1e-12) & (COP_MIN <= x) & (x <= COP_MAX))
    if hip:
        rest &= np.abs(s[:, 3]) <= REST_TOL
    return np.where(fallen, FALLEN, np.where(rest, RECOVERED, RUNNING))


def recovery_map(points, hip, integrate):
    """Outcome of every (x0, xdot0) point, all points stepped together."""
    n = len(points)
    s = np.zeros((n, 4 if hip else 2))
    s[:, 0], s[:, 1] = points[:, 0], points[:, 1]
    bang = np.zeros(n, dtype=int)
    cop, tau, _ = control(s, bang, hip)  # Simulator::new: the input now, memory not kept
    outcome = assess(s, cop, tau, hip)
    live = np.nonzero(outcome == RUNNING)[0]
    s, bang = s[live], bang[live]
    max_steps = int(np.ceil(HORIZON / DT))
    for _ in range(max_steps + 1):
        if live.size == 0:
            break
        cop, tau, bang = control(s, bang, hip)
        s = integrate(s, cop, tau, hip)
        s[np.abs(s) < 1e-150] = 0.0  # run.rs FLUSH_BELOW
        now = assess(s, cop, tau, hip)
        done = now != RUNNING
        if done.any():
            outcome[live[done]] = now[done]
            keep = ~done
            live, s, bang = live[keep], s[keep], bang[keep]
    return outcome


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", choices=["rk4", "rk45"], default="rk4")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--points", help="only these X0:V0 grid points (comma separated), for a quick run")
    args = ap.parse_args()
    xs, vs = axis(-0.2, 0.2, 0.02), axis(-0.5, 0.5, 0.1)
    points = np.array([(x, v) for x in xs for v in vs])
    if args.points:
        points = np.array([[float(c) for c in pv.split(":")] for pv in args.points.split(",")])
    integrate = rk4 if args.method == "rk4" else rk45
    for name, hip in [("lipm ankle", False), ("lippfm ankle+hip", True)]:
        secs = []
        for _ in range(max(1, args.reps)):
            t0 = time.perf_counter()
            outcome = recovery_map(points, hip, integrate)
            secs.append(time.perf_counter() - t0)
        ok = outcome == RECOVERED
        print(json.dumps({
            "peer": f"numpy-{args.method}" if args.method == "rk4" else "scipy-rk45",
            "map": name, "runs": len(points), "recovered": int(ok.sum()),
            "seconds": statistics.median(secs), "reps": len(secs),
            "outcomes": "".join("1" if v else "0" for v in ok),
        }), flush=True)


if __name__ == "__main__":
    main()
