"""A NavEnv episode, step by step: random (v, ω) commands, or the planner's own decisions (--planner).

    python examples/navenv_episode.py [--planner] [--world crossing] [--seed 0]
"""

import argparse
import sys

try:
    from rna_bullet.env import NavEnv
except ModuleNotFoundError as exc:  # the [gym] extra is not installed
    sys.exit(f"error: {exc}")

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--planner", action="store_true", help="let the RNA planner drive instead of random commands")
ap.add_argument("--world", default="crossing")
ap.add_argument("--seed", type=int, default=0)
args = ap.parse_args()

env = NavEnv(args.world, control="planner" if args.planner else "velocity")
obs, info = env.reset(seed=args.seed)
env.action_space.seed(args.seed)
total, steps, done = 0.0, 0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    total, steps, done = total + reward, steps + 1, terminated or truncated
print(f"{steps} steps, {info['t']:.2f} s: {info['status']}, reward {total:.2f}, min clearance {info['min_clearance']:.3f} m")
env.close()
