#!/usr/bin/env bash
# Make sure Debian's chromium and chromium-driver are installed (the monitor's browser tests
# need them). Quiet and quick when both are present; otherwise installs them non-interactively
# as root (CI runs as root). Never fails the build: the tests skip with a reason if this could
# not install them.
set -u
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "ensure-chromium: chromium/chromedriver missing and not root; browser tests will skip" >&2
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "ensure-chromium: no apt-get; browser tests will skip" >&2
    exit 0
fi
echo "ensure-chromium: installing chromium and chromium-driver (Debian packages)" >&2
export DEBIAN_FRONTEND=noninteractive
if apt-get update -qq >/dev/null && \
   apt-get install -y -qq chromium chromium-driver >/dev/null; then
    echo "ensure-chromium: installed $(chromium --version 2>/dev/null)" >&2
else
    echo "ensure-chromium: apt-get install failed; browser tests will skip" >&2
fi
exit 0
