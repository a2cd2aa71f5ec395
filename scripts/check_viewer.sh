#!/usr/bin/env bash
# Renders gaitstop's self-contained HTML animation in headless Chromium and fails
# unless it plays and shows what it should: canvas, overlay readout, timeline,
# autoplay, the robot framed (at least a quarter of the frame's height, not cut),
# and a short video recorded from it (scripts/check_viewer.py says how).
# Usage: bash scripts/check_viewer.sh [OUT_DIR]   (run from the checkout; uses .venv)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/check_viewer}
mkdir -p "$out"
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "check_viewer needs Chromium and chromedriver on the PATH, and this user cannot install them."
    echo "Debian/Ubuntu: sudo apt-get install chromium chromium-driver"
    echo "elsewhere: install Chromium (or Google Chrome) and the matching chromedriver"
    echo "(https://googlechromelabs.github.io/chrome-for-testing/), then rerun."
    exit 1
  fi
  echo "installing Debian's chromium and chromium-driver ..."
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
fi
.venv/bin/gaitstop stabilize --robot rabbit --scenario hard --duration 1 --out "$out" >/dev/null
.venv/bin/python scripts/check_viewer.py "$out/animation.html" "$out/screenshot.png"
