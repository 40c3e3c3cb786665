#!/usr/bin/env bash
# Perception set-up (docs/perception.md): installs numpy, onnx and
# onnxruntime from PyPI (only when missing), writes the test models into
# target/perception-models/ and exports ORT_DYLIB_PATH at the wheel's
# libonnxruntime.so. Idempotent. Source it so the export reaches the
# caller:   source scripts/setup/perception.sh
set -euo pipefail
_canopy_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
_canopy_py="${PYTHON:-python3}"
if ! command -v "$_canopy_py" >/dev/null 2>&1 || ! "$_canopy_py" -m pip --version >/dev/null 2>&1; then
    if ! "$_canopy_py" -c 'import numpy, onnx, onnxruntime' >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
        echo "==> apt-get install python3 python3-pip" >&2
        apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3 python3-pip >&2
    fi
fi
if ! "$_canopy_py" -c 'import numpy, onnx, onnxruntime' >/dev/null 2>&1; then
    echo "==> pip install numpy onnx onnxruntime" >&2
    "$_canopy_py" -m pip install --quiet --disable-pip-version-check numpy onnx onnxruntime >&2 \
        || "$_canopy_py" -m pip install --quiet --disable-pip-version-check --break-system-packages numpy onnx onnxruntime >&2
fi
_canopy_lib="$("$_canopy_py" -c 'import onnxruntime, os, glob; d = os.path.join(os.path.dirname(onnxruntime.__file__), "capi"); print(sorted(glob.glob(os.path.join(d, "libonnxruntime.so*")))[0])')"
export ORT_DYLIB_PATH="$_canopy_lib"
export CANOPY_PERCEPTION_MODELS="$_canopy_root/target/perception-models"
"$_canopy_py" "$_canopy_root/scripts/perception/make_models.py" "$CANOPY_PERCEPTION_MODELS"
echo "==> perception: ORT_DYLIB_PATH=$ORT_DYLIB_PATH, models in $CANOPY_PERCEPTION_MODELS" >&2
unset _canopy_root _canopy_py _canopy_lib
