#!/usr/bin/env bash
# The whole test suite, as CI runs it: formatting, lints (which also type-check
# the benchmarks: --all-targets), and every test. Installs what it needs; needs no network
# beyond the package registries.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
    echo "error: cargo not found; install Rust (https://rustup.rs) first" >&2
    exit 2
fi
rustup component add rustfmt clippy >/dev/null 2>&1 || true
bash scripts/setup/ros1.sh   # Debian's ROS 1 master, tools and rospy (tests/ros1.rs)

echo "==> setup: check-jsonschema (schema tests)"
export PATH="$HOME/.local/bin:$PATH"
bash scripts/setup/jsonschema.sh

# onnxruntime, numpy, onnx (PyPI) and the test models; exports ORT_DYLIB_PATH.
source scripts/setup/perception.sh

echo "==> setup: local LLM (llama-server + Gemma 3 270M, cached)"
bash scripts/setup/llm.sh

echo "==> cargo fmt --check"
cargo fmt --all --check
echo "==> cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "==> cargo test"
cargo test --workspace --locked --no-fail-fast
echo "==> canopy view in a real window (Xvfb, xdotool, xwd; cargo feature view)"
bash scripts/setup/x11.sh
cargo test --locked --features view --test view_window
