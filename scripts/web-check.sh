#!/usr/bin/env bash
# The web build's test: serve target/web on localhost, load the page in headless Chromium
# (software WebGL through SwiftShader), screenshot it and check that the canvas shows the
# workbench, its 3D scene and a VP-STO result planned in the browser (the page is opened
# with ?plan=vpsto; tests/web/check_screenshot.py). Builds the page first when
# it is missing or older than the sources. Usage: scripts/web-check.sh [SCREENSHOT.png]
set -euo pipefail
cd "$(dirname "$0")/.."
py=${CRANEPLAN_PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3)}
shot=${1:-target/web-check.png}
if [ ! -f target/web/index.html ] || [ -n "$(find app/src core/src web assets Cargo.lock -newer target/web/index.html -print -quit)" ]; then
  # A missing page is built with the web-check profile (opt-level 1: half the compile time).
  CRANEPLAN_WEB_PROFILE=${CRANEPLAN_WEB_PROFILE:-web-check} scripts/web-build.sh
fi
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -m http.server "$port" --bind 127.0.0.1 --directory target/web >/dev/null 2>&1 &
server=$!
profile=$(mktemp -d)
trap 'kill $server 2>/dev/null || true; rm -rf "$profile"' EXIT
for _ in $(seq 50); do
  python3 -c "import urllib.request as u; u.urlopen('http://127.0.0.1:$port/index.html')" 2>/dev/null && break
  sleep 0.1
done
rm -f "$shot"
# Virtual time lets the page run until it is idle (wasm compile, first frames) or 30 s.
# The page's clock stands still while it computes, so the screenshot's compute times read
# "< 0.1 ms"; in a real browser they are the planners' times.
timeout 180 chromium --headless=new --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
  --disable-background-networking --disable-component-update --disable-sync --no-first-run \
  --user-data-dir="$profile" --window-size=1400,860 --virtual-time-budget=30000 \
  --screenshot="$shot" "http://127.0.0.1:$port/index.html?plan=vpsto" 2>"$profile/chromium.log" || {
  echo "web-check: chromium failed:"; tail -20 "$profile/chromium.log"; exit 1; }
[ -f "$shot" ] || { echo "web-check: no screenshot"; tail -20 "$profile/chromium.log"; exit 1; }
"$py" tests/web/check_screenshot.py "$shot" --vpsto-result
