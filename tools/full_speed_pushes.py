"""Full-speed pushes on the arm: does the gripper frame keep up with its smoothed target?

python tools/full_speed_pushes.py [--scenes 6] [--directions 16] [--ticks 800]

From the start of each of the first ``--scenes`` ``open`` scenes, the controller is commanded
the planar speed limit (0.35 m/s) in each of ``--directions`` evenly spaced base-frame
directions for ``--ticks`` control ticks (1.6 s: every push reaches the table rectangle's
edge and rests there). Printed: the IK-failure ticks and the pushes that had one, the largest
distance from the commanded frame to the target (the IK flags a failure above
``IK_FAIL_DISTANCE``, 5 mm), the ticks the speed limit slowed
(:mod:`sa_arm.worlds.arm.speed_limit`), and every push with a failure or more than 2 mm of lag.
"""

from __future__ import annotations

import argparse

import numpy as np

from sa_arm.constants import MAX_SPEED
from sa_arm.scene import sample_scene
from sa_arm.worlds.arm.world import ArmWorld


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=6)
    parser.add_argument("--directions", type=int, default=16)
    parser.add_argument("--ticks", type=int, default=800)
    args = parser.parse_args()
    world = ArmWorld()
    rows = []
    for scene in range(args.scenes):
        for k in range(args.directions):
            angle = 2.0 * np.pi * k / args.directions
            world.reset(sample_scene("open", scene))
            c = world.controller
            c.set_velocity(MAX_SPEED * np.array([np.cos(angle), np.sin(angle), 0.0]))
            failed = limited = 0
            lag = 0.0
            for _ in range(args.ticks):
                r = world.tick()
                failed += r.ik_failed
                limited += r.speed_limited
                lag = max(lag, r.target_error)
            rows.append((scene, np.degrees(angle), failed, lag, limited, c.target.copy()))
    print(
        f"{len(rows)} pushes: {sum(r[2] for r in rows)} IK-failure ticks in "
        f"{sum(r[2] > 0 for r in rows)} pushes; largest lag {1e3 * max(r[3] for r in rows):.2f} "
        f"mm; {sum(r[4] for r in rows)} ticks slowed by the speed limit"
    )
    for scene, deg, failed, lag, limited, target in rows:
        if failed or lag > 0.002:
            print(
                f"  scene {scene}, {deg:5.1f} deg: {failed} failure ticks, lag {1e3 * lag:.2f} "
                f"mm, {limited} slowed ticks, ends at base ({target[0]:.3f}, {target[1]:.3f})"
            )


if __name__ == "__main__":
    main()
