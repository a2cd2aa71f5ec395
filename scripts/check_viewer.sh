#!/usr/bin/env bash
# Renders gaitstop's self-contained HTML animation in headless Chromium and fails
# unless the page rendered: the DOM holds the scene's canvas and the overlay's live
# readout, and the screenshot is
# not blank (pixel statistics against an empty page).
# Usage: bash scripts/check_viewer.sh [OUT_DIR]   (run from the checkout; uses .venv)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/check_viewer}
mkdir -p "$out"
if ! command -v chromium >/dev/null 2>&1; then
  echo "installing Debian's chromium ..."
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
.venv/bin/gaitstop stabilize --robot rabbit --scenario hard --duration 1 --out "$out" >/dev/null
.venv/bin/python scripts/check_viewer.py "$out/animation.html" "$out/screenshot.png"
