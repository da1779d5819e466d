"""Vision over the 25 reaching-grid targets: acquisition and reach (gaze on), and what the
fixed eyes see (gaze = false). About 2 minutes on 2 cores. Logic: cpsim.vision.grid."""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> int:
    from cpsim.vision.grid import (
        fixed_eyes_visibility,
        markdown,
        measure_grid,
        stereo_frame_cost_ms,
    )

    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--duration", type=float, default=4.0, help="simulated seconds per run")
    p.add_argument("--json", help="also write the rows to this JSON file")
    p.add_argument("--cost", action="store_true", help="only time one stereo frame")
    args = p.parse_args()
    if args.cost:
        c = stereo_frame_cost_ms()
        print(f"stereo frame (both eyes, 320x240): {c['colour']:.1f} ms colour detection and "
              f"matching; {c['with_truth']:.1f} ms with the segmentation ground truth")
        return 0
    vis = fixed_eyes_visibility()
    seen = [r for r in vis if min(r["right_visible"], r["left_visible"]) >= 0.85]
    print(f"gaze = false: both fixed eyes see the whole ball (>= 85 %) at {len(seen)}/25 "
          "targets: " + ", ".join(f"{r['target_cm']}" for r in seen))
    rows = measure_grid(args.duration, progress=lambda r: print(
        f"  {r['target_cm']}: acquired {r['acquired_s']}, hand {r['hand_to_ball_m']*1e3:.1f} mm",
        file=sys.stderr, flush=True))
    print(markdown(rows))
    ok = sum(r["reached"] for r in rows)
    print(f"\n{ok}/25 acquired and reached within 30 mm")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"grid": rows, "fixed_eyes": vis}, f, indent=1)
    return 0 if ok == 25 else 1


if __name__ == "__main__":
    raise SystemExit(main())
