#!/usr/bin/env bash
# Runs ipm beside its peers and writes BENCHMARKS.md at the repository root (issue 12):
#   - LIPM.fmu against a hand-written C FMU of the same LIPM (benches/peers/lipm_fmu.c), both
#     dlopened by one native host (benches/peers/fmu_host.c): trajectories checked equal, then
#     fmi2DoStep and fmi2GetReal timed (medians, alternated) and counted (callgrind);
#   - `ipm study`'s LIPM ankle and LIPPFM ankle+hip maps against a plain C program, numpy
#     (vectorised RK4), scipy (solve_ivp RK45) and GNU Octave (ode45), every peer's outcomes
#     checked equal to ours at every grid point before its time is compared.
#
# Usage: benches/run.sh [--quick] [--out FILE] [--json FILE]
#   --quick   each bench for a few seconds (the smoke run of tests/python/test_benches.py); writes
#             target/bench-peers/BENCHMARKS-quick.md unless --out is given
# Needs gcc, Python with numpy and scipy (tests/python/.venv when it exists, else python3;
# $PYTHON overrides), optionally valgrind and octave-cli; target/release/ipm ($IPM_BIN overrides)
# is built with `cargo build --release` when missing. Exit 1 when a check fails.
# Not part of the timed test suite (tests/run.sh runs only the --quick smoke test).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build="$root/target/bench-peers"
mkdir -p "$build"

# The C peers. -ffp-contract=off: gcc may otherwise fuse a*b+c into one FMA on targets that have
# it, which Rust never does, and the C FMU must give our numbers exactly.
cflags=(-O2 -ffp-contract=off -Wall -Wextra)
gcc "${cflags[@]}" -fPIC -shared -fvisibility=hidden -o "$build/LIPM_C.so" benches/peers/lipm_fmu.c -lm
gcc "${cflags[@]}" -o "$build/fmu_host" benches/peers/fmu_host.c -ldl -lm
gcc "${cflags[@]}" -o "$build/study" benches/peers/study.c -lm

exe="${IPM_BIN:-$root/target/release/ipm}"
if [ ! -x "$exe" ]; then
  cargo build --release
fi
export IPM_BIN="$exe"

python="${PYTHON:-}"
if [ -z "$python" ]; then
  if [ -x "$root/tests/python/.venv/bin/python" ]; then
    python="$root/tests/python/.venv/bin/python"
  else
    python=python3
  fi
fi
exec "$python" benches/peers/compare.py --build "$build" "$@"
