#!/usr/bin/env bash
# Runs every check of the project: formatting, lints, docs, all Rust tests, then the FMU under
# independent masters (fmpy in a Python venv) and the ROS 2 node against independent DDS and
# ROS 2 libraries (cyclonedds, rosbags). Installs what the tests need on first use: a venv in
# .venv with the packages of tests/python/requirements.txt, fmi-sim in a cache directory.
# Everything that speaks DDS runs inside a private network namespace (scripts/netns-run).
set -euo pipefail
cd "$(dirname "$0")/.."

log=$(mktemp)
trap 'rm -f "$log"' EXIT

echo "== formatting"
cargo fmt --all -- --check
echo "== lints"
cargo clippy --workspace --all-targets --locked -- -D warnings
# The command line without its FMU and ROS 2 targets (features) builds and lints too.
cargo clippy --package gearphase-cli --all-targets --no-default-features --locked -- -D warnings
echo "== docs"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
echo "== Rust tests"
# The ABI tests load the shared library itself: build it with the tests' profile first.
cargo build --locked --profile test --package gearphase-fmu --package gearphase-fmu3 --lib
cargo test --workspace --locked 2>&1 | tee "$log"

echo "== packaging GearPair.fmu"
cargo xtask fmu

echo "== second FMI master: fmi-sim (built once, cached outside the tree)"
tools=${GEARPHASE_TOOLS:-${XDG_CACHE_HOME:-$HOME/.cache}/gearphase/tools}
if [[ ! -x $tools/bin/fmi-sim ]]; then
  if ! dpkg -s libclang-dev >/dev/null 2>&1; then
    sudo=""; [[ $EUID -ne 0 ]] && sudo=sudo
    $sudo apt-get install -y -q libclang-dev >/dev/null 2>&1 || { $sudo apt-get update -q >/dev/null && $sudo apt-get install -y -q libclang-dev >/dev/null; }
  fi
  cargo install --quiet --locked --root "$tools" fmi-sim@0.7.0
fi
export FMI_SIM=$tools/bin/fmi-sim

echo "== Python test peers"
venv=.venv
if [[ ! -x $venv/bin/python ]] || ! $venv/bin/python -c "import fmpy, numpy, pytest, dask.distributed, cyclonedds, rosbags, libcosimpy, junitparser, pythonfmu" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r tests/python/requirements.txt
fi
GEARPAIR_FMU=target/fmu/GearPair.fmu GEARPHASE_BIN=target/debug/gearphase \
  "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/python --ignore tests/python/test_ros.py --ignore tests/python/test_ros_sim.py --ignore tests/python/test_scenario_ros.py 2>&1 | tee -a "$log"

echo "== ROS 2 node against cyclonedds and rosbags (private network namespace)"
GEARPHASE_ROS_NODE=target/debug/gear_pair_node GEARPHASE_BIN=target/debug/gearphase \
  scripts/netns-run "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/python/test_ros.py tests/python/test_ros_sim.py tests/python/test_scenario_ros.py 2>&1 | tee -a "$log"

# One closing line for the whole run (cargo prints one per test binary, pytest one).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     /^[0-9]+ (passed|failed)/ && / in [0-9.]+s/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "tests: %d passed, %d failed\n", p, f; exit (f > 0) }' "$log"
