#!/usr/bin/env bash
# The real workbench window under Xvfb, driven with xdotool as a user would: open the
# trees scenario and drag a tree, switch to the wall scenario, drag the goal (the
# via-point net re-plans on every move), run VP-STO, and take a screenshot after each
# step with xwd. Look at the PNGs afterwards.
#
#   scripts/desktop-check.sh [OUT_DIR]        (default: target/desktop-check)
#
# CRANEPLAN=path/to/craneplan picks the binary (default: builds and uses the debug one).
# Coordinates below are window pixels of the default 1400x860 layout (egui is laid out
# deterministically); the window is placed at (0, 0) since Xvfb runs no window manager.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/desktop-check}"
mkdir -p "$out"

need=()
command -v Xvfb >/dev/null || need+=(xvfb)
command -v xdotool >/dev/null || need+=(xdotool)
command -v xwd >/dev/null || need+=(x11-apps)
command -v xwdtopnm >/dev/null || need+=(netpbm)
ls /usr/share/vulkan/icd.d/lvp_icd.*.json >/dev/null 2>&1 || need+=(mesa-vulkan-drivers)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq && apt-get install -y -qq "${need[@]}"
fi

bin="${CRANEPLAN:-}"
if [ -z "$bin" ]; then
  cargo build -q -p craneplan-app --bin craneplan
  bin="${CARGO_TARGET_DIR:-target}/debug/craneplan"
fi

display=":$(( 90 + RANDOM % 100 ))"
Xvfb "$display" -screen 0 1400x860x24 -nolisten tcp >"$out/xvfb.log" 2>&1 &
xvfb=$!
app=""
cleanup() {
  [ -n "$app" ] && kill "$app" 2>/dev/null || true
  kill "$xvfb" 2>/dev/null || true
}
trap cleanup EXIT
export DISPLAY="$display"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
for _ in $(seq 100); do xdotool getdisplaygeometry >/dev/null 2>&1 && break; sleep 0.1; done

"$bin" gui >"$out/app.log" 2>&1 &
app=$!
win=$(timeout 60 xdotool search --sync --onlyvisible --name "craneplan workbench" | head -1)
echo "window $win"
sleep "${SETTLE:-4}"

shot() { # NAME: screenshot of the whole screen as PNG
  xwd -root -silent | xwdtopnm 2>/dev/null | pnmtopng >"$out/$1.png"
  echo "wrote $out/$1.png"
}
click() { xdotool mousemove "$1" "$2" sleep 0.2 click 1 sleep "${3:-1.5}"; }
drag() { # X0 Y0 X1 Y1: press, move in steps, release
  xdotool mousemove "$1" "$2" sleep 0.3 mousedown 1 sleep 0.3
  for i in 1 2 3 4 5 6 7 8; do
    xdotool mousemove $(( $1 + ($3 - $1) * i / 8 )) $(( $2 + ($4 - $2) * i / 8 )) sleep 0.25
  done
  xdotool mouseup 1 sleep 1.5
}

shot 0-start
# Scenario "trees" (side panel), then drag the second tree in the 3D view.
click ${TREES_BUTTON:-131 36} 3
shot 1-trees
drag ${TREE_DRAG:-917 422 782 503}
shot 2-tree-placed
# Back to the wall: the via-point net plans at once; drag the goal's height handle up.
click ${WALL_BUTTON:-80 36} 3
drag ${GOAL_DRAG:-822 453 822 390}
shot 3-goal-dragged-network
# The expert, in the background, then both on one timeline.
click ${VPSTO_BUTTON:-66 297} 1
sleep "${EXPERT_WAIT:-40}" # VP-STO takes a few seconds in a debug build (progress bar meanwhile)
shot 4-expert-and-network
kill -0 "$app" 2>/dev/null || { echo "the workbench exited early:"; cat "$out/app.log"; exit 1; }
echo "desktop check done; look at $out/*.png"
