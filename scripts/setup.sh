#!/usr/bin/env bash
# Create .venv and install the suite with its test tools. Idempotent; safe to rerun.
# torch is installed first, pinned to the CPU build 2.13.0 that pip takes from local disk,
# so that the package's torch requirement is already satisfied and nothing larger is fetched.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check "torch==2.13.0"
.venv/bin/python -m pip install -q --disable-pip-version-check -e ".[test]"
# Optional: the browser and GL library of the interactive decision maker's end-to-end test
# (pbmorl.interactive; tests/test_interactive_browser.py skips without them). Installed with apt
# when missing and apt is usable (root); otherwise a one-line note, and setup goes on.
if [ "${PBMORL_SKIP_BROWSER:-0}" != "1" ]; then
  missing=""
  command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
  command -v chromedriver >/dev/null 2>&1 || missing="$missing chromium-driver"
  # MuJoCo's offscreen rendering (MUJOCO_GL=egl) needs libEGL with Mesa's EGL vendor
  ldconfig -p 2>/dev/null | grep 'libEGL_mesa\.so\.0' >/dev/null || \
    missing="$missing libegl1 libegl-mesa0 libgl1"
  if [ -n "$missing" ]; then
    apt_install() {
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
        $missing >/dev/null 2>&1
    }
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = "0" ] && \
        { apt_install || { apt-get update -q >/dev/null 2>&1 && apt_install; }; }; then
      echo "setup: installed$missing (interactive browser test)"
    else
      echo "setup: note: could not install$missing with apt; the browser test will be skipped"
    fi
  fi
fi
