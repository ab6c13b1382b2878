#!/usr/bin/env python3
"""Side-by-side peer for gprl's DQN: Stable-Baselines3 DQN with the RL-Zoo hyperparameters
(rl-baselines3-zoo hyperparams/dqn.yml; thesis Table D.1), the same as
crates/experiments/configs/cartpole-dqn-mlp.toml / crates/experiments/configs/lunarlander-dqn-mlp.toml.

Protocol (the same as `gprl compare`):
* train `--steps` env steps (SB3 finishes the last `train_freq` rollout, as ours does);
* optional solve check (`--solve-check-every E`): after every E-th training episode, SB3's
  `EvalCallback` runs 10 deterministic (greedy) evaluation episodes on a separate env;
  `StopTrainingOnRewardThreshold` (with `--stop-when-solved`) stops training the first time the
  mean reaches the threshold (CartPole 475, LunarLander 200). Time to solve = training wall time
  until then, evaluation time excluded (as `gprl`'s runner excludes its solve checks);
  `--check-episodes N` sets the check's episodes (default 10);
* `--keep-best` (gprl's `--keep-best`): checks run for the whole run, `EvalCallback` saves the
  best-scoring model (`best_model_save_path`), and the final evaluation runs on that model;
* then `--eval-episodes` (30) evaluation episodes of the final (or solved) model, greedy
  (`deterministic=True`, SB3's `evaluate_policy` default) unless `--eval-eps` is given.

Observations are raw (the zoo does not normalise CartPole or LunarLander); `--normalize` wraps
the env in `VecNormalize(norm_reward=False)` (what the thesis did).

Prints one JSON line per seed.
Run: nice -n 5 tools/.venv/bin/python tools/bench_sb3_dqn.py --seeds 0,1,2 [--env CartPole-v1]
     [--steps 50000] [--solve-check-every 10 --stop-when-solved] [--threads 1]
     [--solve-check-every 10 --check-episodes 20 --keep-best]
"""
import argparse
import json
import os
import shutil
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

ZOO = {
    "CartPole-v1": dict(
        steps=50_000, threshold=475.0,
        kw=dict(learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000,
                gamma=0.99, target_update_interval=10, train_freq=256, gradient_steps=128,
                exploration_fraction=0.16, exploration_final_eps=0.04,
                policy_kwargs=dict(net_arch=[256, 256]))),
    "LunarLander-v3": dict(
        steps=100_000, threshold=200.0,
        kw=dict(learning_rate=6.3e-4, batch_size=128, buffer_size=50_000, learning_starts=0,
                gamma=0.99, target_update_interval=250, train_freq=4, gradient_steps=-1,
                exploration_fraction=0.12, exploration_final_eps=0.1,
                policy_kwargs=dict(net_arch=[256, 256]))),
}


class EpisodeEvalCallback(EvalCallback):
    """SB3's EvalCallback, triggered after every `every_episodes`-th training episode (gprl's
    solve check counts episodes) instead of every `eval_freq` calls. Records the training wall
    time (evaluations excluded) and steps at the first evaluation that reaches the threshold."""

    def __init__(self, eval_env, every_episodes, threshold, stop, **kw):
        stop_cb = StopTrainingOnRewardThreshold(reward_threshold=threshold) if stop else None
        super().__init__(eval_env, callback_on_new_best=stop_cb, eval_freq=1, verbose=0, **kw)
        self.every_episodes, self.threshold = every_episodes, threshold
        self.episodes, self.excluded, self.excluded_cpu = 0, 0.0, 0.0
        self.t_start = None
        self.time_to_solve = self.steps_to_solve = None
        self.checks = []

    def _on_training_start(self):
        super()._on_training_start()
        self.t_start = time.perf_counter()

    def _on_step(self) -> bool:
        if not self.locals["dones"][0]:
            return True
        self.episodes += 1
        if self.episodes % self.every_episodes:
            return True
        if self.time_to_solve is not None and self.best_model_save_path is None:
            return True
        t0, c0 = time.perf_counter(), time.process_time()
        trained_s = t0 - self.t_start - self.excluded  # training time so far, checks excluded
        cont = super()._on_step()
        self.excluded += time.perf_counter() - t0
        self.excluded_cpu += time.process_time() - c0
        self.checks.append((self.num_timesteps, float(self.last_mean_reward)))
        if self.last_mean_reward >= self.threshold and self.time_to_solve is None:
            self.time_to_solve = trained_s
            self.steps_to_solve = self.num_timesteps
        return cont


def make_venv(env_id, normalize):
    venv = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
    return VecNormalize(venv, norm_obs=True, norm_reward=False) if normalize else venv


def evaluate(model, venv, episodes, eps, seed):
    venv.seed(seed)
    obs = venv.reset()
    rng = np.random.default_rng(seed)
    rets, ret = [], 0.0
    while len(rets) < episodes:
        act, _ = model.predict(obs, deterministic=True)
        if eps > 0 and rng.random() < eps:
            act = np.array([venv.action_space.sample()])
        obs, r, done, _ = venv.step(act)
        ret += float(r[0])
        if done[0]:
            rets.append(ret)
            ret = 0.0
    return rets


def run(a, seed):
    spec = ZOO[a.env]
    steps = a.steps or spec["steps"]
    venv = make_venv(a.env, a.normalize)
    venv.seed(seed)
    model = DQN("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **spec["kw"])
    cb = None
    best_dir = tempfile.mkdtemp(prefix="sb3-best-") if a.keep_best else None
    if a.solve_check_every:
        eval_venv = make_venv(a.env, a.normalize)
        if a.normalize:
            eval_venv.training = False
        eval_venv.seed(seed + 10_000)
        cb = EpisodeEvalCallback(eval_venv, a.solve_check_every, spec["threshold"],
                                 a.stop_when_solved, n_eval_episodes=a.check_episodes,
                                 deterministic=True, best_model_save_path=best_dir)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, callback=cb)
    train_s, train_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    excluded = cb.excluded if cb else 0.0
    excluded_cpu = cb.excluded_cpu if cb else 0.0
    trained_steps, kept_best, kept_steps = int(model.num_timesteps), None, None
    if best_dir is not None:
        best_path = os.path.join(best_dir, "best_model.zip")
        if os.path.exists(best_path):
            model = DQN.load(best_path, device="cpu")
            kept_best = max(m for _, m in cb.checks)
            kept_steps = int(model.num_timesteps)
        shutil.rmtree(best_dir, ignore_errors=True)

    ev = make_venv(a.env, a.normalize)
    if a.normalize:
        ev.obs_rms = venv.obs_rms.copy()
        ev.training = False
    t0 = time.perf_counter()
    rets = evaluate(model, ev, a.eval_episodes, a.eval_eps, seed + 20_000)
    eval_s = time.perf_counter() - t0
    return {
        "peer": "stable-baselines3", "version": __import__("stable_baselines3").__version__,
        "torch": torch.__version__, "torch_threads": torch.get_num_threads(), "env": a.env,
        "seed": seed, "normalize": a.normalize, "steps": trained_steps,
        "train_wall_s": train_s - excluded, "train_cpu_s": train_cpu_s - excluded_cpu,
        "solve_check_wall_s": excluded, "solve_check_cpu_s": excluded_cpu, "eval_wall_s": eval_s,
        "eval_mean_return": float(np.mean(rets)), "eval_std_return": float(np.std(rets)),
        "eval_max_return": float(np.max(rets)), "eval_episodes": len(rets),
        "eval_returns": [float(r) for r in rets],
        "eval_eps": a.eval_eps,
        "time_to_solve_s": cb.time_to_solve if cb else None,
        "steps_to_solve": cb.steps_to_solve if cb else None,
        "solve_checks": cb.checks if cb else None,
        "check_episodes": a.check_episodes if cb else None,
        "kept_best": kept_best, "kept_best_steps": kept_steps,
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="CartPole-v1", choices=sorted(ZOO))
    p.add_argument("--seeds", default="0", help="comma list, or a range a-b (inclusive)")
    p.add_argument("--steps", type=int, default=0, help="0 = the zoo's n_timesteps")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--eval-episodes", type=int, default=30)
    p.add_argument("--eval-eps", type=float, default=0.0, help="epsilon in evaluation (0 = greedy)")
    p.add_argument("--normalize", action="store_true")
    p.add_argument("--solve-check-every", type=int, default=0, help="training episodes")
    p.add_argument("--stop-when-solved", action="store_true")
    p.add_argument("--check-episodes", type=int, default=10, help="episodes per solve check")
    p.add_argument("--keep-best", action="store_true",
                   help="check for the whole run and evaluate the best check's model")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    if "-" in a.seeds:
        lo, hi = map(int, a.seeds.split("-"))
        seeds = list(range(lo, hi + 1))
    else:
        seeds = [int(s) for s in a.seeds.split(",")]
    for s in seeds:
        print(json.dumps(run(a, s)), flush=True)


if __name__ == "__main__":
    main()
