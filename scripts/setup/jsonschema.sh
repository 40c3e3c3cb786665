#!/usr/bin/env bash
# Installs check-jsonschema (PyPI), the real JSON-Schema validator the
# schema tests run (tests/schema_validator.rs). Idempotent.
set -euo pipefail
if command -v check-jsonschema >/dev/null 2>&1; then
    exit 0
fi
PY=python3
if ! command -v "$PY" >/dev/null 2>&1 || ! "$PY" -m pip --version >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
        apt-get update -qq
        apt-get install -y -qq python3-pip python3-venv >/dev/null
    fi
fi
# A user-level install keeps the system Python untouched (PEP 668 aware).
"$PY" -m pip install --quiet --user check-jsonschema 2>/dev/null \
    || "$PY" -m pip install --quiet --user --break-system-packages check-jsonschema
command -v check-jsonschema >/dev/null 2>&1 || {
    echo "error: check-jsonschema installed but not on PATH (add \$HOME/.local/bin)" >&2
    exit 2
}
