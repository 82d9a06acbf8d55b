#!/usr/bin/env bash
# The one test command: installs what is missing, then runs the checks, every cargo test and the
# Python benches. Usage: tests/run.sh            (from anywhere in the repo)
# Env: IPM_SKIP_CHECKS=1 skips fmt/clippy; IPM_PYTEST_ARGS adds pytest arguments.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
start=$(date +%s)
step() { printf '\n== %s (%ss)\n' "$*" "$(( $(date +%s) - start ))"; }

step "system packages"
need=()
# The viewer tests (tests/python/test_viewer.py) screenshot the native viewer under Xvfb with
# software Vulkan and the web viewer in chromium with software WebGL.
viewer_pkgs="xvfb xauth mesa-vulkan-drivers libvulkan1 libgl1-mesa-dri libegl1 libxkbcommon-x11-0
  libxcursor1 libxrandr2 libxi6 libx11-xcb1 chromium chromium-driver"
# The benchmark peers' smoke run (tests/python/test_benches.py): GNU Octave's ode45 study and
# callgrind instruction counts (about 70 s to install Octave on a fresh machine).
bench_pkgs="octave valgrind"
# Zenoh through a router across network namespaces (tests/python/test_netns.py): ip and tc.
net_pkgs="iproute2"
for pkg in libclang-dev pkg-config libfontconfig1-dev libfreetype-dev python3-venv $viewer_pkgs $bench_pkgs $net_pkgs; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "installing: ${need[*]}"
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${need[@]}" >/dev/null
fi

step "python venv (tests/requirements.txt)"
venv="$root/tests/python/.venv"
stamp="$venv/.requirements.sha256"
want=$(sha256sum tests/requirements.txt | cut -d' ' -f1)
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check -r tests/requirements.txt
  echo "$want" > "$stamp"
fi

if [ "${IPM_SKIP_CHECKS:-0}" != "1" ]; then
  step "cargo fmt --check"
  cargo fmt --all -- --check
  step "no import cycles between modules (scripts/module_cycles.py)"
  python3 scripts/module_cycles.py
  step "cargo clippy -D warnings"
  cargo clippy --workspace --all-targets --release -- -D warnings
  step "cargo doc -D warnings (every public item documented, every link resolved)"
  RUSTDOCFLAGS="-D warnings" cargo doc --workspace --release --no-deps --lib --quiet
fi

step "cargo test (release profile: shares the build the Python benches load)"
cargo test --workspace --release

# Each cargo bench once (criterion's --test; the telemetry bench then takes 20,000 samples): they
# build and run; their numbers are not checked (benchmarks are not timed tests).
step "cargo bench smoke run"
cargo bench --workspace --bench '*' -- --test

step "python benches"
export IPM_REPO="$root"
set +e
"$venv/bin/python" -m pytest -q tests/python ${IPM_PYTEST_ARGS:-}
rc=$?
set -e
if [ $rc -eq 5 ]; then
  echo "pytest collected no tests: treating as failure"
  exit 1
fi

# After the Python benches: this rebuilds the workspace crates (not their dependencies: the same
# feature set otherwise) and the FMU library with the test-only model (docs/adding-a-model.md),
# which the benches must not load.
step "cargo test with the test-only model in the registry"
cargo test --release --workspace --features ipm/test-model --test registry --test fmu_import
# That build wrote its FMU library over target/release/deps/libipm_fmu.so (a cdylib's name has
# no hash), and cargo still counts the default build fresh: `ipm fmu` would then package the
# test-model library, whose units do not match the modelDescription.xml files (found when the
# main job ran after this script). Build the default library again (the workspace crates only).
step "the default FMU library back in target/release"
touch fmu/src/lib.rs
cargo build --release
step "done"
exit $rc
