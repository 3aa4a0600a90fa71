#!/usr/bin/env bash
# Browser end-to-end tests of the web UI (`touchline serve`): Debian's
# chromium driven headless by playwright-core (no browser download).
# Screenshots of each page land in artifacts/ (look at them).
set -euo pipefail
cd "$(dirname "$0")/../.."
export DEBIAN_FRONTEND=noninteractive

if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    apt-get update -q
    apt-get install -y -q chromium chromium-driver
fi
chromium --version

cargo build -p touchline
mkdir -p artifacts
(cd web-tests && npm ci --no-audit --no-fund)
(cd web-tests && TOUCHLINE_BIN="$PWD/../target/debug/touchline" ARTIFACTS="$PWD/../artifacts" npm test)
ls -l artifacts/web-*.png
