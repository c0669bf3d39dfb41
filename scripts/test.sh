#!/usr/bin/env bash
# Runs every check of the project: formatting, lints, and all tests of the workspace.
# Installs what the tests need first (nothing beyond the Rust toolchain so far).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== formatting"
cargo fmt --all -- --check
echo "== lints"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== tests"
cargo test --workspace --locked
echo "== docs"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
