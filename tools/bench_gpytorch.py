"""GPyTorch timings of the steps in crates/gp/benches/gp.rs, one thread, float64.

- exact GP: negative log marginal likelihood + gradient (ExactMarginalLogLikelihood, Cholesky
  forced with max_cholesky_size) at N = 500 and 2000, D = 5, ScaleKernel(RBF ARD), ZeroMean;
- SVGP: one Adam step (VariationalELBO on a minibatch of 128 + backward + Adam.step) at
  M = 512 and M = 128, D = 5 (whitened VariationalStrategy, CholeskyVariationalDistribution);
- deep GP: one Adam step of GPyTorch's DeepGP example shape: 3 hidden DeepGPLayers of 5 units
  + an output layer, M = 128 per unit, B = 128, 10 likelihood samples (DeepApproximateMLL).

Prints one JSON object {name: median wall-clock seconds, "thread_cpu_seconds": {name: median
CPU seconds of the (single) compute thread}}. Run: tools/.venv/bin/python tools/bench_gpytorch.py
"""
import json
import statistics
import sys
import time

import gpytorch
import torch

torch.set_num_threads(1)
torch.set_default_dtype(torch.float64)
torch.manual_seed(0)
REPEATS = int(sys.argv[1]) if len(sys.argv) > 1 else 15


def data(n, d):
    x = torch.rand(n, d) * 4 - 2
    y = sum(torch.sin(x[:, k] * (1 + 0.3 * k)) for k in range(d)) + 0.1 * torch.randn(n)
    return x, y


CPU = {}


def median_time(fn, repeats=REPEATS, warmup=3, name=None):
    """Median wall-clock seconds of `fn`; the median thread CPU time goes to CPU[name]."""
    for _ in range(warmup):
        fn()
    ts, cs = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        fn()
        cs.append(time.thread_time() - c)
        ts.append(time.perf_counter() - t)
    if name is not None:
        CPU[name] = statistics.median(cs)
    return statistics.median(ts)


class ExactModel(gpytorch.models.ExactGP):
    def __init__(self, x, y, lik):
        super().__init__(x, y, lik)
        self.mean_module = gpytorch.means.ZeroMean()
        self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=x.size(1)))

    def forward(self, x):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


class SvgpModel(gpytorch.models.ApproximateGP):
    def __init__(self, z):
        vd = gpytorch.variational.CholeskyVariationalDistribution(z.size(0))
        vs = gpytorch.variational.VariationalStrategy(self, z, vd, learn_inducing_locations=True)
        super().__init__(vs)
        self.mean_module = gpytorch.means.ConstantMean()
        self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=z.size(1)))

    def forward(self, x):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


class DgpLayer(gpytorch.models.deep_gps.DeepGPLayer):
    def __init__(self, d_in, d_out, m, linear_mean):
        shape = torch.Size([d_out]) if d_out is not None else torch.Size([])
        z = torch.randn(d_out, m, d_in) if d_out is not None else torch.randn(m, d_in)
        vd = gpytorch.variational.CholeskyVariationalDistribution(m, batch_shape=shape)
        vs = gpytorch.variational.VariationalStrategy(self, z, vd, learn_inducing_locations=True)
        super().__init__(vs, d_in, d_out)
        self.mean_module = gpytorch.means.LinearMean(d_in, batch_shape=shape) if linear_mean else gpytorch.means.ConstantMean(batch_shape=shape)
        self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(batch_shape=shape, ard_num_dims=d_in), batch_shape=shape)

    def forward(self, x):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


class Dgp(gpytorch.models.deep_gps.DeepGP):
    def __init__(self, d, h, hidden, m):
        super().__init__()
        dims = [d] + [h] * hidden
        self.hidden = torch.nn.ModuleList([DgpLayer(dims[i], h, m, True) for i in range(hidden)])
        self.out = DgpLayer(h, None, m, False)
        self.likelihood = gpytorch.likelihoods.GaussianLikelihood()

    def forward(self, x):
        for layer in self.hidden:
            x = layer(x)
        return self.out(x)


def main():
    res = {"torch": torch.__version__, "gpytorch": gpytorch.__version__, "threads": torch.get_num_threads()}
    # exact GP
    for n in (500, 2000):
        x, y = data(n, 5)
        lik = gpytorch.likelihoods.GaussianLikelihood()
        model = ExactModel(x, y, lik)
        mll = gpytorch.mlls.ExactMarginalLogLikelihood(lik, model)
        model.train()

        def step():
            model.zero_grad()
            with gpytorch.settings.max_cholesky_size(100000):
                loss = -mll(model(x), y) * n
                loss.backward()

        name = f"exact_mll_grad_n{n}_d5"
        res[name] = median_time(step, repeats=max(5, REPEATS // 3) if n > 1000 else REPEATS, name=name)
    # SVGP
    x, y = data(2048, 5)
    for m in (512, 128):
        model = SvgpModel(x[torch.randperm(2048)[:m]].clone())
        lik = gpytorch.likelihoods.GaussianLikelihood()
        mll = gpytorch.mlls.VariationalELBO(lik, model, num_data=2048)
        opt = torch.optim.Adam(list(model.parameters()) + list(lik.parameters()), lr=0.01)
        model.train()
        lik.train()
        xb, yb = x[:128], y[:128]

        def step():
            opt.zero_grad()
            loss = -mll(model(xb), yb)
            loss.backward()
            opt.step()

        name = f"svgp_adam_step_m{m}_b128_d5"
        res[name] = median_time(step, name=name)
    # deep GP
    model = Dgp(5, 5, 3, 128)
    mll = gpytorch.mlls.DeepApproximateMLL(gpytorch.mlls.VariationalELBO(model.likelihood, model, num_data=2048))
    opt = torch.optim.Adam(model.parameters(), lr=0.01)
    model.train()
    xb, yb = x[:128], y[:128]

    def dstep():
        opt.zero_grad()
        with gpytorch.settings.num_likelihood_samples(10):
            loss = -mll(model(xb), yb)
        loss.backward()
        opt.step()

    name = "dgp_adam_step_l4_h5_m128_b128_s10"
    res[name] = median_time(dstep, repeats=max(5, REPEATS // 2), name=name)
    res["thread_cpu_seconds"] = CPU
    print(json.dumps(res))


if __name__ == "__main__":
    main()
