#!/usr/bin/env python3
"""Side-by-side peer for gprl's DQN: Stable-Baselines3 DQN on CartPole-v1 with the RL-Zoo
hyperparameters of thesis Table D.1 (the same as configs/cartpole-dqn-mlp.toml), trained on
VecNormalize'd observations (norm_reward=False), then 30 evaluation episodes with the final
epsilon (deterministic=False, as the thesis evaluated). Prints one JSON line.

Run: tools/.venv/bin/python tools/bench_sb3_dqn.py [--seed 0] [--steps 50000] [--threads 1]
"""
import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

p = argparse.ArgumentParser()
p.add_argument("--seed", type=int, default=0)
p.add_argument("--steps", type=int, default=50_000)
p.add_argument("--threads", type=int, default=1)
p.add_argument("--eval-episodes", type=int, default=30)
a = p.parse_args()
torch.set_num_threads(a.threads)

venv = VecNormalize(DummyVecEnv([lambda: gym.make("CartPole-v1")]), norm_obs=True, norm_reward=False)
venv.seed(a.seed)
model = DQN(
    "MlpPolicy", venv, learning_rate=2.3e-3, batch_size=64, buffer_size=100_000,
    learning_starts=1000, gamma=0.99, target_update_interval=10, train_freq=256,
    gradient_steps=128, exploration_fraction=0.16, exploration_final_eps=0.04,
    policy_kwargs=dict(net_arch=[256, 256]), seed=a.seed, device="cpu", verbose=0,
)
t0, c0 = time.perf_counter(), time.process_time()
model.learn(total_timesteps=a.steps)
train_s, train_cpu_s = time.perf_counter() - t0, time.process_time() - c0

venv.training = False
rets = []
t0 = time.perf_counter()
obs = venv.reset()
ret = 0.0
while len(rets) < a.eval_episodes:
    act, _ = model.predict(obs, deterministic=False)
    obs, r, done, info = venv.step(act)
    ret += float(r[0])
    if done[0]:
        rets.append(ret)
        ret = 0.0
eval_s = time.perf_counter() - t0
print(json.dumps({"peer": "stable-baselines3", "version": __import__("stable_baselines3").__version__,
                  "torch_threads": a.threads, "seed": a.seed, "steps": a.steps,
                  "train_wall_s": train_s, "train_cpu_s": train_cpu_s, "eval_wall_s": eval_s,
                  "eval_mean_return": float(np.mean(rets)), "eval_std_return": float(np.std(rets)),
                  "eval_episodes": len(rets)}))
