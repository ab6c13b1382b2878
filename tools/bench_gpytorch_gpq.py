#!/usr/bin/env python3
"""Side-by-side peer for gprl's GP-Q (SVGP) per-environment-step cost at the thesis
configuration: M = 512 inducing points (standard-normal init, learned), scaled SE-ARD kernel,
constant mean, Gaussian likelihood, input = 4 normalised CartPole state dims + action index
(D = 5), refit every 32 steps with 30 Adam steps (lr 1e-3) on minibatches of 128 drawn from the
FIFO dataset (warm-started), TD targets from the posterior mean (max over 2 actions), and one
joint Thompson draw over the 2 actions per step — the GPyTorch code path of the thesis, on
synthetic transitions (the env itself costs microseconds). Prints one JSON line.

Run: tools/.venv/bin/python tools/bench_gpytorch_gpq.py [--steps 640] [--threads 1]
"""
import argparse
import json
import time

import gpytorch
import numpy as np
import torch

p = argparse.ArgumentParser()
p.add_argument("--steps", type=int, default=640)
p.add_argument("--threads", type=int, default=1)
p.add_argument("--m", type=int, default=512)
a = p.parse_args()
torch.set_num_threads(a.threads)
torch.manual_seed(0)
dtype = torch.float64
D, M, REFIT, NB, B, GAMMA = 5, a.m, 32, 30, 128, 0.99


class SVGP(gpytorch.models.ApproximateGP):
    def __init__(self, z):
        vd = gpytorch.variational.CholeskyVariationalDistribution(z.size(0))
        vs = gpytorch.variational.VariationalStrategy(self, z, vd, learn_inducing_locations=True)
        super().__init__(vs)
        self.mean_module = gpytorch.means.ConstantMean()
        self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=D))

    def forward(self, x):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


model = SVGP(torch.randn(M, D, dtype=dtype)).to(dtype)
lik = gpytorch.likelihoods.GaussianLikelihood().to(dtype)
opt = torch.optim.Adam(list(model.parameters()) + list(lik.parameters()), lr=1e-3)
rng = np.random.default_rng(0)
X, Y = [], []
pending = []
t0 = time.perf_counter()
obs = rng.standard_normal(4)
for t in range(a.steps):
    # Thompson sampling: one joint draw over the 2 actions of this state
    model.eval()
    with torch.no_grad():
        xa = torch.tensor(np.array([np.append(obs, 0.0), np.append(obs, 1.0)]), dtype=dtype)
        f = model(xa).rsample()
    act = int(torch.argmax(f))
    nxt = rng.standard_normal(4)
    pending.append((obs, act, 1.0, nxt, rng.random() < 0.05))
    obs = nxt
    if (t + 1) % REFIT == 0:
        with torch.no_grad():
            nx = torch.tensor(np.array([np.append(p[3], a_) for p in pending for a_ in (0.0, 1.0)]), dtype=dtype)
            q = model(nx).mean.reshape(-1, 2).max(dim=1).values.numpy()
        for (s, ac, r, _, term), qn in zip(pending, q):
            X.append(np.append(s, ac))
            Y.append(r + (0.0 if term else GAMMA * qn))
        X, Y = X[-20000:], Y[-20000:]
        pending = []
        model.train(); lik.train()
        xt = torch.tensor(np.array(X), dtype=dtype)
        yt = torch.tensor(np.array(Y), dtype=dtype)
        mll = gpytorch.mlls.VariationalELBO(lik, model, num_data=len(Y))
        for _ in range(NB):
            idx = torch.randint(0, len(Y), (min(B, len(Y)),))
            opt.zero_grad()
            loss = -mll(model(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
wall = time.perf_counter() - t0
print(json.dumps({"peer": "gpytorch", "version": gpytorch.__version__, "torch_threads": a.threads,
                  "M": M, "steps": a.steps, "wall_s": wall, "s_per_step": wall / a.steps,
                  "cpu_s": time.process_time()}))
