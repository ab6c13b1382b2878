#!/usr/bin/env python3
"""SB3-parity fixture for gprl's SAC update: Stable-Baselines3's own `SAC.train` on fixed weights,
fixed minibatches and fixed injected noise.

Writes crates/rl/tests/fixtures/sac_parity.json: for each case the initial weights of the actor,
the critics and the target critics (PyTorch layout: Linear weights [out, in]), log(ent_coef), the
minibatches, the standard normals that `torch.distributions.Normal.rsample` draws (injected by
replacing `torch.distributions.normal._standard_normal`), what `SAC.train` logs, and every weight
after the update. Cases: squashed Gaussian with a learned α (1-d and 2-d actions, two calls of one
gradient step), a fixed α with `target_update_interval = 2` in one call of three gradient steps,
and gSDE with a learned α.

Run: tools/.venv/bin/python tools/sac_parity_fixture.py
The Rust side is crates/rl/tests/sac_parity.rs.
"""
import json
import os

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch as th
import torch.distributions.normal as normal_mod
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure
from stable_baselines3.common.type_aliases import ReplayBufferSamples

th.set_num_threads(1)
OBS_DIM = 3


class Dummy(gym.Env):
    """Only the spaces matter: the update never steps the env."""

    def __init__(self, act_dim):
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-2.0, 2.0, (act_dim,), np.float32)

    def reset(self, seed=None, options=None):
        return np.zeros(OBS_DIM, np.float32), {}

    def step(self, action):
        return np.zeros(OBS_DIM, np.float32), 0.0, False, False, {}


# The injected standard normals, consumed in order by Normal.rsample inside SAC.train (the
# policy's construction draws its own).
QUEUE = []
REAL_STANDARD_NORMAL = normal_mod._standard_normal


def fake_standard_normal(shape, dtype, device):
    if not QUEUE:
        return REAL_STANDARD_NORMAL(shape, dtype=dtype, device=device)
    t = QUEUE.pop(0)
    assert tuple(t.shape) == tuple(shape), (t.shape, shape)
    return t.to(dtype)


normal_mod._standard_normal = fake_standard_normal


def linear(m):
    return {"weight": m.weight.detach().tolist(), "bias": m.bias.detach().tolist()}


def mlp(seq):
    return [linear(m) for m in seq if isinstance(m, th.nn.Linear)]


def weights(model):
    actor = model.actor
    out = {
        "actor_latent": mlp(actor.latent_pi),
        "critic": [mlp(q) for q in model.critic.q_networks],
        "critic_target": [mlp(q) for q in model.critic_target.q_networks],
    }
    if model.use_sde:
        mu = actor.mu[0]  # Sequential(Linear, Hardtanh)
        out["actor_mu"] = linear(mu)
        out["actor_log_std"] = actor.log_std.detach().tolist()  # [k, d] parameter
    else:
        out["actor_mu"] = linear(actor.mu)
        out["actor_log_std"] = linear(actor.log_std)
    if model.log_ent_coef is not None:
        out["log_ent_coef"] = float(model.log_ent_coef.detach().item())
    return out


def make_case(name, act_dim, rng, use_sde, ent_coef, calls, target_update_interval=1,
              log_ent_coef=None):
    net_arch = [8, 6]
    model = SAC(
        "MlpPolicy",
        Dummy(act_dim),
        learning_rate=3e-3,
        buffer_size=100,
        learning_starts=0,
        batch_size=16,
        tau=0.05,
        gamma=0.97,
        ent_coef=ent_coef,
        target_update_interval=target_update_interval,
        use_sde=use_sde,
        policy_kwargs=dict(net_arch=net_arch, log_std_init=-0.8),
        seed=int(rng.integers(1 << 30)),
        device="cpu",
    )
    model.set_logger(configure(None, []))
    with th.no_grad():
        # Targets differ from the critics, so that using the wrong one shows.
        for p in model.critic_target.parameters():
            p.add_(th.tensor(rng.uniform(-0.1, 0.1, p.shape), dtype=p.dtype))
        # A mean head large enough to exercise the squash (and gSDE's mean clip).
        mu = model.actor.mu[0] if use_sde else model.actor.mu
        mu.weight.mul_(4.0)
        if use_sde:
            model.actor.log_std.add_(th.tensor(rng.uniform(-0.5, 0.5, model.actor.log_std.shape),
                                               dtype=th.float32))
        if log_ent_coef is not None:
            model.log_ent_coef.fill_(log_ent_coef)
    case = {
        "name": name,
        "obs_dim": OBS_DIM,
        "act_dim": act_dim,
        "net_arch": net_arch,
        "use_sde": use_sde,
        "ent_coef": ent_coef,
        "target_entropy": float(model.target_entropy),
        "learning_rate": 3e-3,
        "tau": 0.05,
        "gamma": 0.97,
        "target_update_interval": target_update_interval,
        "initial": weights(model),
        "calls": [],
    }
    k = net_arch[-1]
    for gradient_steps in calls:
        batches, noises = [], []
        for _ in range(gradient_steps):
            b = 16
            f32 = lambda *s: rng.uniform(-1, 1, s).astype(np.float32)
            batch = {
                "obs": f32(b, OBS_DIM) * 2,
                "actions": f32(b, act_dim) * 0.95,
                "next_obs": f32(b, OBS_DIM) * 2,
                "rewards": (f32(b, 1) - 1.0),
                "dones": (rng.uniform(size=(b, 1)) < 0.2).astype(np.float32),
            }
            batches.append(batch)
            if use_sde:
                # reset_noise(): exploration_mat [k, d] (used), exploration_matrices [1, k, d]
                e = th.tensor(rng.standard_normal((k, act_dim)), dtype=th.float32)
                QUEUE.append(e)
                QUEUE.append(th.tensor(rng.standard_normal((1, k, act_dim)), dtype=th.float32))
                noises.append({"matrix": e.reshape(-1).tolist()})
            else:
                e1 = th.tensor(rng.standard_normal((b, act_dim)), dtype=th.float32)
                e2 = th.tensor(rng.standard_normal((b, act_dim)), dtype=th.float32)
                QUEUE.extend([e1, e2])
                noises.append({"obs": e1.reshape(-1).tolist(), "next_obs": e2.reshape(-1).tolist()})
        samples = [
            ReplayBufferSamples(
                observations=th.tensor(x["obs"]),
                actions=th.tensor(x["actions"]),
                next_observations=th.tensor(x["next_obs"]),
                dones=th.tensor(x["dones"]),
                rewards=th.tensor(x["rewards"]),
            )
            for x in batches
        ]
        model.replay_buffer.sample = lambda batch_size, env=None: samples.pop(0)
        model.train(gradient_steps=gradient_steps, batch_size=16)
        assert not QUEUE and not samples
        logs = {
            key.split("/")[1]: float(v)
            for key, v in model.logger.name_to_value.items()
            if key in ("train/critic_loss", "train/actor_loss", "train/ent_coef",
                       "train/ent_coef_loss")
        }
        case["calls"].append({
            "gradient_steps": gradient_steps,
            "batches": [{k: v.reshape(-1).tolist() for k, v in x.items()} for x in batches],
            "noise": noises,
            "logs": logs,
            "after": weights(model),
        })
    return case


def main():
    rng = np.random.default_rng(20260614)
    cases = [
        make_case("gauss_d1_auto", 1, rng, False, "auto", [1, 1], log_ent_coef=-0.4),
        make_case("gauss_d2_auto", 2, rng, False, "auto", [1, 1]),
        make_case("gauss_d2_fixed_tui2", 2, rng, False, 0.2, [3], target_update_interval=2),
        make_case("sde_d2_auto", 2, rng, True, "auto", [1, 1], log_ent_coef=-1.0),
    ]
    out = {
        "made_by": "tools/sac_parity_fixture.py",
        "stable_baselines3": stable_baselines3.__version__,
        "torch": th.__version__,
        "cases": cases,
    }
    path = os.path.join(os.path.dirname(__file__), "..", "crates", "rl", "tests", "fixtures",
                        "sac_parity.json")
    with open(path, "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print("wrote", os.path.normpath(path), os.path.getsize(path), "bytes")


if __name__ == "__main__":
    main()
