#!/usr/bin/env bash
# Opens a real report in headless Chromium (Debian's `chromium`, installed with apt-get when missing
# and running as root) and checks it: no console errors, no missing images, only file:/data: URLs,
# at least 5 figures; a full-page screenshot goes to target/report-screenshot.png. A page with a
# broken image must fail the same check (so the check can fail). Called by scripts/test.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
venv=${MWM_PIPE_VENV:-.venv}
bin="${CARGO_TARGET_DIR:-target}/release/mwm-pipe"
chromium=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$chromium" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    chromium=$(command -v chromium)
  else
    echo "test-browser: chromium is missing: install it (apt-get install chromium) and rerun" >&2
    exit 1
  fi
fi
if ! "$venv/bin/python" -c "import websocket" 2>/dev/null; then
  "$venv/bin/pip" install --quiet --disable-pip-version-check websocket-client
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
"$bin" --data "$work/data" --reports "$work/reports" run tests/browser/pipeline.yaml -j 2 --quiet
out=${CARGO_TARGET_DIR:-target}/report-screenshot.png
"$venv/bin/python" tests/browser/check_page.py "$chromium" "$work/reports/browser/index.html" "$out" 5
# The same check on a page with a missing image must fail.
sed 's#<img src="data:image/png;base64,#<img src="missing.png" data-was="#' \
  "$work/reports/browser/index.html" > "$work/reports/browser/broken.html"
if "$venv/bin/python" tests/browser/check_page.py "$chromium" "$work/reports/browser/broken.html" \
  "$work/broken.png" 5 2>"$work/broken.err"; then
  echo "test-browser: FAILED: a page with missing images passed the check" >&2
  exit 1
fi
grep -q "images missing" "$work/broken.err"
echo "test-browser: passed in $(( $(date +%s) - start )) s (screenshot: $out)"
