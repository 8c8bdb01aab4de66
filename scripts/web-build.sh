#!/usr/bin/env bash
# Build the workbench for the browser into target/web/ (index.html + pkg/): the `craneplan`
# binary for wasm32-unknown-unknown (its main() is the workbench, app/src/web.rs), then
# wasm-bindgen's JS loader. Serve the folder over http://localhost (WebGPU needs a secure
# context; WebGL2 works anywhere), e.g. `python3 -m http.server -d target/web 8080`.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target add wasm32-unknown-unknown >/dev/null 2>&1 || true
# wasm-bindgen's CLI must be the exact version of the crate in Cargo.lock.
want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/"/, "", $3); print $3 }' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | cut -d' ' -f2 || true)
if [ "$have" != "$want" ]; then
  echo "web-build: installing wasm-bindgen-cli $want (once; cached in ~/.cargo/bin)"
  # Not --locked: its lock file names a webpki-roots the registry mirror lacks.
  # No default features: its TLS download support (rustls, ring) is not needed to bind.
  cargo install -q wasm-bindgen-cli --version "$want" --no-default-features
fi
# CRANEPLAN_WEB_PROFILE=web-check (scripts/web-check.sh in CI) builds at opt-level 1.
profile=${CRANEPLAN_WEB_PROFILE:-release}
cargo build -p craneplan-app --bin craneplan --profile "$profile" --locked --target wasm32-unknown-unknown
out=target/web
rm -rf "$out.tmp" && mkdir -p "$out.tmp"
wasm-bindgen --target web --no-typescript --out-dir "$out.tmp/pkg" \
  "target/wasm32-unknown-unknown/$profile/craneplan.wasm"
cp web/index.html "$out.tmp/"
rm -rf "$out" && mv "$out.tmp" "$out"
echo "web-build: $(du -sh "$out" | cut -f1) in $out (serve it: python3 -m http.server -d $out 8080)"
