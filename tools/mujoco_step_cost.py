#!/usr/bin/env python3
"""What a rollout step of HumanoidStandup-v5 costs from Python: bare `mujoco.mj_step` (frame_skip
substeps) against `env.unwrapped.step` (gymnasium's reward and observation included) and against
one batched `mujoco.rollout` call, from a state saved with `mj_getState` (the numbers behind
docs/design/python.md's choice of `env.unwrapped.step` for `gprl.control.MPC`).

Run: tools/.venv/bin/python tools/mujoco_step_cost.py [--samples 64 --horizon 30 --repeats 8]
"""
import argparse
import os
import time

import gymnasium as gym
import mujoco
import numpy as np
from mujoco import rollout


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--horizon", type=int, default=30)
    p.add_argument("--repeats", type=int, default=8)
    a = p.parse_args()
    env = gym.make("HumanoidStandup-v5")
    env.reset(seed=0)
    u = env.unwrapped
    m, d = u.model, u.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)
    ctrl = np.random.default_rng(0).uniform(-0.4, 0.4, size=(a.samples, a.horizon, m.nu))
    n = a.repeats * a.horizon
    t = time.perf_counter()
    for k in range(a.repeats):
        mujoco.mj_setState(m, d, s0, spec)
        for h in range(a.horizon):
            u.step(ctrl[k, h])
    through_env = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for k in range(a.repeats):
        mujoco.mj_setState(m, d, s0, spec)
        for h in range(a.horizon):
            d.ctrl[:] = ctrl[k, h]
            mujoco.mj_step(m, d, nstep=u.frame_skip)
    bare = (time.perf_counter() - t) / n
    full = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, full, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl5 = np.repeat(ctrl, u.frame_skip, axis=1)
    rollout.rollout(m, d, np.tile(full, (a.samples, 1)), ctrl5)  # warm-up
    t = time.perf_counter()
    rollout.rollout(m, d, np.tile(full, (a.samples, 1)), ctrl5)
    batched = (time.perf_counter() - t) / (a.samples * a.horizon)
    print(f"HumanoidStandup-v5, per env step ({u.frame_skip} substeps), load {os.getloadavg()[0]:.1f}:")
    print(f"  env.unwrapped.step      {through_env * 1e6:7.1f} µs")
    print(f"  bare mujoco.mj_step     {bare * 1e6:7.1f} µs  (Python adds {100 * (through_env / bare - 1):.0f} %)")
    print(f"  mujoco.rollout (batch)  {batched * 1e6:7.1f} µs  (no cfrc_ext: no impact cost)")


if __name__ == "__main__":
    main()
