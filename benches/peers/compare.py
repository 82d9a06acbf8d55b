"""Runs every peer beside ours and writes BENCHMARKS.md (called by benches/run.sh, which builds
the C peers first; see there for the usage).

Nothing is compared before it is checked: the C FMU's trajectories must equal LIPM.fmu's (1e-12)
before any fmi2DoStep time is reported, and every study peer's outcome at every grid point (so
its recovered counts) must equal `ipm study`'s before its time is. Times are medians over
repeated runs, reported as ratios of medians beside the medians themselves; instruction counts
(callgrind) do not depend on machine load and back the ratios up.
"""

import argparse
import csv
import datetime
import json
import os
import pathlib
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time
import zipfile

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parents[1]
MAPS = [("lipm ankle", "lipm", "ankle"), ("lippfm ankle+hip", "lippfm", "ankle+hip")]
SCENARIOS = ["rest-1ms", "rest-10ms", "push-1ms", "push-10ms", "getreal"]
SCENARIO_TEXT = {
    "rest-1ms": "fmi2DoStep, h = 1 ms, at rest",
    "rest-10ms": "fmi2DoStep, h = 10 ms, at rest",
    "push-1ms": "fmi2DoStep, h = 1 ms, push and recovery",
    "push-10ms": "fmi2DoStep, h = 10 ms, push and recovery",
    "getreal": "fmi2GetReal of every Real output (one call)",
}
CALLS = {"rest-1ms": 3000, "rest-10ms": 300, "push-1ms": 3000, "push-10ms": 300, "getreal": 3000}


def log(msg):
    print(f"[benches] {msg}", file=sys.stderr, flush=True)


def run(cmd, env=None, check=True, cwd=None):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env, cwd=cwd)
    if check and p.returncode != 0:
        raise SystemExit(f"benches: {' '.join(map(str, cmd))} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return p


def json_lines(text):
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


def first_line(cmd):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True)
        return (p.stdout or p.stderr).strip().splitlines()[0]
    except (OSError, IndexError):
        return "not installed"


# ---- our side ----

def ipm_binary():
    exe = pathlib.Path(os.environ.get("IPM_BIN", REPO / "target" / "release" / "ipm"))
    for _ in range(6):  # the binary may be relinked under us: wait for it a little
        if exe.exists():
            return exe
        time.sleep(10)
    raise SystemExit(f"benches: {exe} not found: build it with `cargo build --release` (or set IPM_BIN)")


def package_fmus(ipm, work, build):
    """Extracts our LIPM.fmu and assembles the C peer as an .fmu beside it."""
    fmus = work / "fmu"
    shutil.rmtree(fmus, ignore_errors=True)
    run([ipm, "fmu", "--out", fmus])
    ours = work / "LIPM"
    shutil.rmtree(ours, ignore_errors=True)
    with zipfile.ZipFile(fmus / "LIPM.fmu") as z:
        z.extractall(ours)
    peer = work / "LIPM_C"
    shutil.rmtree(peer, ignore_errors=True)
    (peer / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(HERE / "LIPM_C.modelDescription.xml", peer / "modelDescription.xml")
    shutil.copy(build / "LIPM_C.so", peer / "binaries" / "linux64" / "LIPM_C.so")
    with zipfile.ZipFile(work / "LIPM_C.fmu", "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(peer.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(peer).as_posix())
    return ours, peer


def ours_study(ipm, work, threads, reps):
    """`ipm study` restricted to one map per invocation; the study time it logs (the runs and
    its two-run bisection: --tolerance 10 brackets [0, 5] m/s at once), per map."""
    out = {}
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads), NO_COLOR="1", RUST_LOG="info")
    for name, model, strategies in MAPS:
        secs, walls = [], []
        folder = work / "study" / model
        for _ in range(reps):
            t0 = time.perf_counter()
            p = run([ipm, "study", "--models", model, "--strategies", strategies, "--tolerance", "10",
                     "--quiet", "--out", folder], env=env)
            walls.append(time.perf_counter() - t0)
            m = re.search(r"study ran.*?seconds=([0-9.eE+-]+)", p.stderr)
            if not m:
                raise SystemExit(f"benches: no 'study ran ... seconds=' line from ipm study:\n{p.stderr}")
            secs.append(float(m.group(1)))
        with open(folder / "runs.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        out[name] = {
            "seconds": statistics.median(secs), "wall": statistics.median(walls), "reps": reps,
            "runs": len(rows), "recovered": sum(r["recovered"] == "true" for r in rows),
            "outcomes": "".join("1" if r["recovered"] == "true" else "0" for r in rows),
            "points": [(float(r["x0_m"]), float(r["xdot0_mps"])) for r in rows],
            "time_s": [float(r["time_s"]) for r in rows],
        }
    return out


# ---- the FMU comparison ----

def callgrind_total(cmd, toggle, out, env=None):
    run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={toggle}",
         *cmd], env=env)
    m = re.search(r"^(?:totals|summary):\s+(\d+)", out.read_text(), re.M)
    if not m:
        raise SystemExit(f"benches: no instruction total in {out}")
    return int(m.group(1))


def study_instructions(ipm, build, work):
    """Instructions of each map's runs: ours inside ipm::run::run_case (the 231 runs and the two
    bisection runs; rayon's scheduling and the files are outside), the C program's whole main."""
    counts = {}
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    for name, model, strategies in MAPS:
        ours = callgrind_total([ipm, "study", "--models", model, "--strategies", strategies,
                                "--tolerance", "10", "--quiet", "--out", work / "study-cg" / model],
                               "ipm::run::run_case*", work / f"callgrind.study.ours.{model}.out", env)
        c = callgrind_total([build / "study", 1, model], "main", work / f"callgrind.study.c.{model}.out")
        counts[name] = {"ours": ours, "c": c}
    return counts


def callgrind(host, fmu_dir, scenario, calls, work):
    """Instructions per fmi2DoStep (fmi2GetReal) call, inclusive, of one FMU in one scenario."""
    fn = "fmi2GetReal" if scenario == "getreal" else "fmi2DoStep"
    total = callgrind_total([host, "count", fmu_dir, scenario, calls], fn,
                            work / f"callgrind.{fmu_dir.name}.{scenario}.out",
                            env=dict(os.environ, LD_BIND_NOW="1"))
    return total / calls


def fmu_bench(host, ours, peer, work, quick):
    res = {"check": json_lines(run([host, "check", ours, peer], check=False).stdout)}
    res["check_pass"] = bool(res["check"]) and res["check"][-1].get("pass") is True
    if not res["check_pass"]:
        log("the C FMU's trajectories differ from LIPM.fmu's: no FMU times reported")
        return res
    res["time"] = json_lines(run([host, "time", ours, peer, 3 if quick else 31]).stdout)
    res["fmpy"] = json_lines(run([sys.executable, HERE / "fmpy_pair.py", ours, peer, 3 if quick else 15]).stdout)
    if shutil.which("valgrind"):
        counts = {}
        for s in (["rest-1ms"] if quick else SCENARIOS):
            calls = CALLS[s] // 10 if quick else CALLS[s]
            counts[s] = {"ours": callgrind(host, ours, s, calls, work),
                         "c": callgrind(host, peer, s, calls, work), "calls": calls}
        res["instructions"] = counts
    return res


# ---- the study peers ----

def quick_points(ours):
    """The grid points our study decides within 0.3 s in both maps (fallen and recovered ones
    among them): what Octave, at ~10 ms per 1 ms ode45 interval, runs in a few seconds."""
    a, b = (ours[name] for name, _, _ in MAPS)
    return [p for p, t1, t2 in zip(a["points"], a["time_s"], b["time_s"]) if max(t1, t2) <= 0.3]


def peer_runs(build, python, quick, subset):
    """Every peer's maps as {peer: {map: result}} (Octave on `subset` only with --quick)."""
    peers = {}
    c = run([build / "study", 3 if quick else 11])
    peers["C (gcc -O2)"] = {d["map"]: d for d in json_lines(c.stdout)}
    for method, label in [("rk4", "numpy, vectorised RK4"), ("rk45", "scipy solve_ivp RK45")]:
        p = run([python, HERE / "study_numpy.py", "--method", method, "--reps", 1 if quick else 3])
        peers[label] = {d["map"]: d for d in json_lines(p.stdout)}
    octave = shutil.which("octave-cli")
    if octave:
        args = [octave, "-q", "--no-window-system", HERE / "study_ode45.m", 1 if quick else 3]
        if quick:
            args.append(",".join(f"{x!r}:{v!r}" for x, v in subset))
        peers["GNU Octave ode45"] = {d["map"]: d for d in json_lines(run(args).stdout)}
    return peers, bool(octave)


def matches(ours_map, peer_map, subset):
    """Whether the peer's outcome at every point it ran equals ours there (hence its count)."""
    if peer_map["runs"] == ours_map["runs"]:
        return peer_map["outcomes"] == ours_map["outcomes"] and peer_map["recovered"] == ours_map["recovered"]
    index = {p: i for i, p in enumerate(ours_map["points"])}
    want = "".join(ours_map["outcomes"][index[p]] for p in subset)
    return peer_map["runs"] == len(subset) and peer_map["outcomes"] == want


# ---- the report ----

def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()
    return {"nproc": os.cpu_count(), "cpu": cpu, "kernel": platform.release(),
            "load": f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"}


def versions(python):
    v = {}
    v["gcc"] = first_line(["gcc", "--version"])
    v["python"] = run([python, "-c", "import sys; print(sys.version.split()[0])"]).stdout.strip()
    v["numpy"] = run([python, "-c", "import numpy; print(numpy.__version__)"]).stdout.strip()
    v["scipy"] = run([python, "-c", "import scipy; print(scipy.__version__)"]).stdout.strip()
    v["octave"] = first_line(["octave-cli", "--version"]) if shutil.which("octave-cli") else "not installed"
    v["valgrind"] = first_line(["valgrind", "--version"]) if shutil.which("valgrind") else "not installed"
    head = run(["git", "rev-parse", "HEAD"], cwd=REPO, check=False).stdout.strip()
    dirty = run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO, check=False).stdout.strip()
    v["ipm commit"] = head + (" (with uncommitted changes)" if dirty else "")
    return v


def fmt_ratio(r):
    return f"{r:.1f}" if r >= 10 else (f"{r:.2f}" if r >= 0.1 else f"{r:.2g}")


def fmt_s(s):
    return f"{s * 1e3:.1f} ms" if s < 10 else f"{s:.1f} s"


def report(res, quick):
    L = []
    L.append("# Benchmarks: ipm beside the tools users would pick instead")
    L.append("")
    L.append(f"Written by `benches/run.sh{' --quick' if quick else ''}` on {res['date']} (issue 12, "
             "\"Benchmarks in the repository\"). Rerun it to refresh this file; `--quick` is the "
             "smoke run the tests use (`tests/python/test_benches.py`).")
    if quick:
        L.append("")
        L.append("**Quick run**: a few repetitions, Octave on a subset of points: the checks hold, "
                 "the ratios are rough.")
    m = res["machine"]
    L += ["", "## Machine and versions", "",
          f"- {m['nproc']} CPUs (`nproc`), {m['cpu']}, Linux {m['kernel']}; load average at the "
          f"start {m['load']} (other builds ran beside it: ratios of medians of alternated runs and "
          "instruction counts are what to read, not the absolute times)"]
    for k, v in res["versions"].items():
        L.append(f"- {k}: {v}")

    f = res["fmu"]
    L += ["", "## fmi2DoStep and fmi2GetReal: LIPM.fmu against a hand-written C FMU", "",
          "`benches/peers/lipm_fmu.c` (FMI 2.0 CS, `gcc -O2`) is the same LIPM, RK4, ankle law "
          "(sampled at the start of every internal step and held over its RK4 stages, as ours), "
          "recovery monitor, variables and value references as `LIPM.fmu`. "
          "`benches/peers/fmu_host.c` dlopens both into one process and drives them with the same "
          "calls, alternating which goes first; push scenarios start at rest, apply "
          "`input.push` = 15 N for 0.1 s and run 3 s of simulated time.", "",
          "Same trajectories first (every Real output and both flags after every step):", "",
          "| case | steps | max abs difference | flags equal | pass |", "|---|---:|---:|---|---|"]
    for c in f["check"][:-1]:
        L.append(f"| {c['check']} | {c['steps']} | {c['max_abs_diff']:.3g} | {c['flags_equal']} | {c['pass']} |")
    if not f["check_pass"]:
        L += ["", "**The trajectories differ: no times are reported.**"]
    else:
        L += ["", "Wall time per call, medians of alternated repetitions:", "",
              "| call | ours (median) | C (median) | ours / C |", "|---|---:|---:|---:|"]
        for t in f["time"]:
            L.append(f"| {SCENARIO_TEXT[t['scenario']]} | {t['ours_ns']:.1f} ns | {t['c_ns']:.1f} ns | "
                     f"**{fmt_ratio(t['ratio'])}x** |")
        reps = f["time"][0]["reps"]
        L.append(f"\n({reps} repetitions of {f['time'][0]['calls']} calls at 1 ms, "
                 f"{f['time'][1]['calls']} at 10 ms.)")
        L += ["", "Through fmpy (`FMU2Slave.fmi2DoStep`, fmpy's lowest-level call, from Python; "
              "`benches/peers/fmpy_pair.py`, at rest, alternated, medians):", "",
              "| call | ours (median) | C (median) | ours / C |", "|---|---:|---:|---:|"]
        for t in f["fmpy"]:
            L.append(f"| fmi2DoStep through fmpy, h = {t['h'] * 1e3:g} ms | {t['ours_ns'] / 1e3:.2f} us | "
                     f"{t['c_ns'] / 1e3:.2f} us | **{fmt_ratio(t['ratio'])}x** |")
        if "instructions" in f:
            L += ["", "Instructions per call (`valgrind --tool=callgrind --toggle-collect=fmi2DoStep` "
                  "or `fmi2GetReal`, inclusive, one process per FMU and scenario; independent of load):",
                  "", "| call | ours | C | ours / C |", "|---|---:|---:|---:|"]
            for s, c in f["instructions"].items():
                L.append(f"| {SCENARIO_TEXT[s]} | {c['ours']:.0f} | {c['c']:.0f} | **{fmt_ratio(c['ours'] / c['c'])}x** |")

    s = res["study"]
    L += ["", "## The study's maps: `ipm study` against numpy/scipy, C and Octave", "",
          "The LIPM ankle and LIPPFM ankle+hip maps (231 runs each, the paper's grid, Table 1 "
          "defaults). Every peer is the same grid, run loop (1 ms control period, zero-order hold, "
          "monitor after every step, 10 s horizon), controller and recovery and fall criteria as "
          "`src/study`, `src/run.rs` and `src/strategy/balance.rs`; only the integrator differs "
          "where its name says so. Ours: `ipm study --models M --strategies S --tolerance 10` "
          "(the study time it logs: the 231 runs plus a two-run bisection), one map per "
          "invocation. Peers time the computation of the map in-process (no start-up, no files):", "",
          "- C: `benches/peers/study.c`, `gcc -O2`, one run after the other, one thread;",
          "- numpy: `benches/peers/study_numpy.py --method rk4`, the same fixed-step RK4 with every "
          "grid point of the map stepped together as arrays;",
          "- scipy: `study_numpy.py --method rk45`, `solve_ivp(method=\"RK45\", rtol=1e-10, "
          "atol=1e-12)` over each 1 ms control interval, every running point as one system;",
          "- Octave: `benches/peers/study_ode45.m`, `ode45` the same way (RelTol 1e-10, AbsTol "
          "1e-12, MaxStep 1 ms: its default, a tenth of the interval, takes ten steps where one "
          "meets the tolerance).",
          "", "Recovered points, checked per grid point against ours before any time is compared:", "",
          "| peer | " + " | ".join(n for n, _, _ in MAPS) + " | every point as ours |",
          "|---|" + "---:|" * len(MAPS) + "---|"]
    ours1 = s["ours"][1]
    L.append("| ipm study | " + " | ".join(f"{ours1[n]['recovered']}/{ours1[n]['runs']}" for n, _, _ in MAPS) + " | (reference) |")
    for peer, maps in s["peers"].items():
        cells = []
        for n, _, _ in MAPS:
            d = maps[n]
            cells.append(f"{d['recovered']}/{d['runs']}" + ("" if d["runs"] == ours1[n]["runs"] else " (subset)"))
        L.append(f"| {peer} | " + " | ".join(cells) + f" | {'yes' if s['match'][peer] else '**NO**'} |")
    if not s["octave"]:
        L.append("| GNU Octave ode45 | not installed | | |")
    L += ["", "Study time, medians (ratio: ours / peer, below 1 means ours is faster):", "",
          "| peer | " + " | ".join(n for n, _, _ in MAPS) + " | both maps | ours (1 thread) / peer | ours (2 threads) / peer |",
          "|---|" + "---:|" * (len(MAPS) + 3)]
    tot = {t: sum(s["ours"][t][n]["seconds"] for n, _, _ in MAPS) for t in (1, 2)}
    for t in (1, 2):
        L.append(f"| ipm study, {t} thread{'s' if t > 1 else ''} | " +
                 " | ".join(fmt_s(s["ours"][t][n]["seconds"]) for n, _, _ in MAPS) + f" | {fmt_s(tot[t])} | | |")
    for peer, maps in s["peers"].items():
        if not s["match"][peer]:
            L.append(f"| {peer} | outcomes differ from ours: no time reported | | | | |")
            continue
        if any(maps[n]["runs"] != ours1[n]["runs"] for n, _, _ in MAPS):
            L.append(f"| {peer} | subset only (--quick): no ratio | | | | |")
            continue
        both = sum(maps[n]["seconds"] for n, _, _ in MAPS)
        L.append(f"| {peer} | " + " | ".join(fmt_s(maps[n]["seconds"]) for n, _, _ in MAPS) +
                 f" | {fmt_s(both)} | **{fmt_ratio(tot[1] / both)}** | **{fmt_ratio(tot[2] / both)}** |")
    reps = {peer: maps[MAPS[0][0]]["reps"] for peer, maps in s["peers"].items()}
    L.append("")
    L.append(f"Repetitions: ipm study {ours1[MAPS[0][0]]['reps']} per map and thread count, " +
             ", ".join(f"{p} {r}" for p, r in reps.items()) + ". "
             f"The whole `ipm study` command (start-up, maps, CSV/JSON, PNG/SVG, figures.rrd) took "
             f"{fmt_s(s['ours'][1][MAPS[0][0]]['wall'])} and {fmt_s(s['ours'][1][MAPS[1][0]]['wall'])} "
             "of wall time per map on one thread.")
    if "instructions" in s:
        L += ["", "Instructions per map (callgrind, one thread; ours: inside `ipm::run::run_case`, "
              "the 231 runs plus the two bisection runs, without rayon's scheduling and the files; "
              "C: its whole `main` for that map; independent of load):", "",
              "| map | ours | C | ours / C |", "|---|---:|---:|---:|"]
        for n, c in s["instructions"].items():
            L.append(f"| {n} | {c['ours'] / 1e6:.1f} M | {c['c'] / 1e6:.1f} M | **{fmt_ratio(c['ours'] / c['c'])}x** |")
    L += ["", "## How to rerun", "", "```sh", "benches/run.sh           # full run: this file", "benches/run.sh --quick   # smoke run (seconds): target/bench-peers/BENCHMARKS-quick.md", "```", "",
          "It needs `gcc`, `valgrind` (optional: instruction counts), Python with numpy and scipy "
          "(`tests/python/.venv`, from `tests/requirements.txt`), GNU Octave (optional: "
          "`apt-get install -y octave`), and `target/release/ipm` (built if missing).", ""]
    return "\n".join(L)


# What follows this line in BENCHMARKS.md is measured by hand (profiles, memory, before/after
# comparisons); a rerun keeps it.
HAND_MARKER = "<!-- Measured by hand below: benches/run.sh keeps what follows this line. -->"


def kept_by_hand(out):
    """The hand-measured part of the file about to be rewritten, from HAND_MARKER on ("" if none)."""
    try:
        old = out.read_text()
    except FileNotFoundError:
        return ""
    at = old.find(HAND_MARKER)
    return "" if at < 0 else "\n" + old[at:]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--build", required=True, type=pathlib.Path)
    ap.add_argument("--out", type=pathlib.Path)
    ap.add_argument("--json", type=pathlib.Path)
    args = ap.parse_args()
    work = args.build / "work"
    work.mkdir(parents=True, exist_ok=True)
    python = sys.executable
    ipm = ipm_binary()
    res = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
           "machine": machine(), "versions": versions(python)}

    log("packaging LIPM.fmu and the C FMU")
    ours_dir, peer_dir = package_fmus(ipm, work, args.build)
    log("FMU: trajectories, times, instruction counts")
    res["fmu"] = fmu_bench(args.build / "fmu_host", ours_dir, peer_dir, work, args.quick)

    log("study: ipm study, 1 and 2 threads")
    reps = 3 if args.quick else 11
    ours = {t: ours_study(ipm, work, t, 1 if args.quick else reps) for t in (1, 2)}
    log("study: peers")
    subset = quick_points(ours[1])
    peers, octave = peer_runs(args.build, python, args.quick, subset)
    match = {}
    for peer, maps in peers.items():
        match[peer] = all(matches(ours[1][n], maps[n], subset) for n, _, _ in MAPS)
        if not match[peer]:
            log(f"{peer}: outcomes differ from ours: its times are not reported")
    res["study"] = {"ours": ours, "peers": peers, "match": match, "octave": octave}
    if shutil.which("valgrind") and not args.quick and match.get("C (gcc -O2)"):
        log("study: instruction counts (callgrind)")
        res["study"]["instructions"] = study_instructions(ipm, args.build, work)

    text = report(res, args.quick)
    out = args.out or (args.build / "BENCHMARKS-quick.md" if args.quick else REPO / "BENCHMARKS.md")
    out.write_text(text + kept_by_hand(out))
    log(f"wrote {out}")
    if args.json:
        slim = json.loads(json.dumps(res, default=str))
        for t in slim["study"]["ours"].values():
            for d in t.values():
                d.pop("time_s", None)
        args.json.write_text(json.dumps(slim, indent=1))
    failed = not res["fmu"]["check_pass"] or not all(match.values())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
