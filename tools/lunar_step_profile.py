#!/usr/bin/env python3
"""How much of Gymnasium's LunarLander step is Box2D's own `world.Step`: the floor for any binding.

The loop is tools/bench_gym_envs.py's (gymnasium.make, action_space.sample() each step, reset on
episode end, seed 0). Three timings per env, each the median of --repeats runs:
  plain   steps/s of the unmodified loop;
  inner   wall time spent inside Box2D.b2World.Step (wrapped at the class level: the SWIG call
          included, the wrapper's own Python frame excluded) per env step, from a second,
          instrumented run;
  share   inner / (wall time per step of the instrumented run);
and, with --cprofile, a cProfile table of one run (top functions by internal time).

Prints one JSON object; the human-readable lines go to stderr.

Run: tools/.venv/bin/python tools/lunar_step_profile.py [--steps N] [--repeats R] [--cprofile]
"""

import argparse
import cProfile
import io
import json
import pstats
import statistics
import sys
import time

import Box2D
import gymnasium as gym

ENVS = ["LunarLander-v3", "LunarLanderContinuous-v3"]


def loop(name, steps):
    env = gym.make(name)
    env.reset(seed=0)
    env.action_space.seed(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return dt


def instrumented(name, steps):
    """(wall seconds of the loop, seconds inside world.Step, number of world.Step calls)."""
    raw = Box2D.b2World.__dict__["Step"]  # restored as found (a builtin, not a descriptor)
    orig = Box2D.b2World.Step
    acc = [0.0, 0]
    clock = time.perf_counter

    def timed(self, *args):
        t = clock()
        orig(self, *args)
        acc[0] += clock() - t
        acc[1] += 1

    Box2D.b2World.Step = timed
    try:
        dt = loop(name, steps)
    finally:
        Box2D.b2World.Step = raw
    return dt, acc[0], acc[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cprofile", action="store_true")
    args = ap.parse_args()
    out = {"gymnasium": gym.__version__, "box2d": Box2D.__version__, "steps": args.steps,
           "repeats": args.repeats, "envs": {}}
    for name in ENVS:
        plain = statistics.median(args.steps / loop(name, args.steps) for _ in range(args.repeats))
        runs = [instrumented(name, args.steps) for _ in range(args.repeats)]
        # world.Step calls include reset's no-op step: per env step, divide by env steps.
        inner_us = statistics.median(r[1] / args.steps * 1e6 for r in runs)
        share = statistics.median(r[1] / r[0] for r in runs)
        calls = runs[0][2]
        rec = {"plain_steps_per_second": plain, "plain_us_per_step": 1e6 / plain,
               "world_step_us_per_env_step": inner_us, "world_step_share": share,
               "world_step_calls": calls,
               "floor_steps_per_second": 1e6 / inner_us}
        out["envs"][name] = rec
        print(f"{name}: {plain:.0f} steps/s ({1e6 / plain:.1f} us/step); world.Step "
              f"{inner_us:.1f} us per env step = {100 * share:.0f}% of the instrumented step; "
              f"a binding that only ran world.Step would reach {1e6 / inner_us:.0f} steps/s",
              file=sys.stderr)
        if args.cprofile:
            pr = cProfile.Profile()
            pr.enable()
            loop(name, args.steps)
            pr.disable()
            s = io.StringIO()
            pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(12)
            print(s.getvalue(), file=sys.stderr)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
