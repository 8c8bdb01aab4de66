"""Check a headless-Chromium screenshot of the web workbench (scripts/web-check.sh).

The page shows the scene when (a) egui drew its side panel on the left (a flat grey, dark
or light theme), and (b) the 3D view on the right shows the ground plane and the truck's
red cab, in the colours the native renderer uses (tests/snapshots/*.png).
With --vpsto-result it also wants VP-STO's blue gripper path and plot lines (the page
was opened with ?plan=vpsto). Exit code 0 = all shown; otherwise the reasons are printed.
"""

import sys

import numpy as np
from PIL import Image


def fraction_near(pixels: np.ndarray, colour, tol: float) -> float:
    d = np.abs(pixels.astype(np.int32) - np.array(colour, dtype=np.int32)).max(axis=-1)
    return float((d <= tol).mean())


def main(path: str, expect_path: bool) -> int:
    img = np.asarray(Image.open(path).convert("RGB"))
    h, w, _ = img.shape
    problems = []
    if img.std() < 5:
        problems.append(f"the page is blank (pixel std {img.std():.1f})")
    # egui's side panel: one flat grey (dark or light theme, as the browser prefers) over
    # most of the left strip.
    left = img[:, : w // 5].reshape(-1, 3)
    colours, counts = np.unique(left, axis=0, return_counts=True)
    panel = colours[counts.argmax()]
    flat = float(counts.max() / len(left))
    if flat < 0.6 or np.ptp(panel) > 6:
        problems.append(f"no egui side panel on the left (most common colour {panel.tolist()} on {flat:.0%}, want a grey on ≥ 60 %)")
    view = img[:, w // 3 :]
    ground = fraction_near(view, (153, 158, 142), 14)
    if ground < 0.10:
        problems.append(f"no ground plane in the 3D view ({ground:.1%} ground-coloured pixels, want ≥ 10 %)")
    red = int(((view[..., 0] > 150) & (view[..., 1] < 90) & (view[..., 2] < 90)).sum())
    if red < 300:
        problems.append(f"no truck cab in the 3D view ({red} red pixels, want ≥ 300)")
    if expect_path:
        r, g, b = (view[..., i].astype(np.int32) for i in range(3))
        blue = int(((b > 180) & (r < 90) & (b - r > 120) & (b - g > 60)).sum())
        if blue < 300:
            problems.append(f"no VP-STO result drawn (path and plot lines: {blue} blue pixels, want ≥ 300)")
    print(f"{path}: {w}x{h}, side panel {flat:.0%} {panel.tolist()}, ground {ground:.1%}, cab {red} red pixels")
    for p in problems:
        print("FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0], "--vpsto-result" in args[1:]))
