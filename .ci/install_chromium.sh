#!/usr/bin/env bash
# Install Debian's headless-capable Chromium for the browser tests (tests/viz/test_browser.py).
# Idempotent: does nothing when /usr/bin/chromium already exists. Needs root (CI runs as root).
set -euo pipefail

if [ -x /usr/bin/chromium ]; then
    echo "chromium present: $(/usr/bin/chromium --version 2>/dev/null || echo '/usr/bin/chromium')"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    SUDO="sudo"
fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# fonts-liberation: a font for meshcat's controls; without any font Chromium still renders WebGL.
$SUDO apt-get install -y -q --no-install-recommends chromium fonts-liberation
echo "chromium installed: $(/usr/bin/chromium --version)"
