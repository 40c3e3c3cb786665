#!/usr/bin/env bash
# Installs what the real-window test of `canopy view` needs
# (tests/view_window.rs): an X server without a display (Xvfb), xdotool to
# find the window and press keys, xwd to grab the screen, and the Mesa
# OpenGL and X client libraries eframe (glow, winit) loads at run time.
# Idempotent: nothing is installed when everything is there.
set -euo pipefail
pkgs=(xvfb xdotool x11-apps libgl1 libegl1 libgl1-mesa-dri libxkbcommon-x11-0
      libxcursor1 libxrandr2 libxi6)
missing=()
for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" \
        || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    if ! command -v apt-get >/dev/null 2>&1 || [ "$(id -u)" != 0 ]; then
        echo "error: missing ${missing[*]} and cannot install them (needs root and apt-get)" >&2
        exit 2
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
for t in Xvfb xdotool xwd; do
    command -v "$t" >/dev/null 2>&1 || { echo "error: $t not on PATH after install" >&2; exit 2; }
done
