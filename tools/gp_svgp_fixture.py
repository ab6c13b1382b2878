"""Reference numbers for gprl's SVGP from GPyTorch, at fixed random parameters.

Model: gpytorch.models.ApproximateGP with CholeskyVariationalDistribution + VariationalStrategy
(whitened, learn_inducing_locations=True), ConstantMean, ScaleKernel(RBFKernel(ard_num_dims=D)),
GaussianLikelihood; float64 throughout (so the variational jitter is GPyTorch's f64 default 1e-6,
added to Kzz and to the prior variance of the data).

Writes crates/gp/tests/fixtures/svgp_gpytorch.json with the data, every parameter in natural units,
GPyTorch's VariationalELBO (which is the ELBO divided by num_data) on the full data and on a
minibatch, the KL, and the predictive mean / variance of f and y at test inputs. Read by
crates/gp/tests/svgp_gpytorch.rs.

Run: tools/.venv/bin/python tools/gp_svgp_fixture.py
"""
import json
import pathlib

import gpytorch
import numpy as np
import torch

torch.set_default_dtype(torch.float64)
rng = np.random.default_rng(20240611)
N, D, M, NT, NB = 50, 3, 10, 15, 20

X = rng.uniform(-2.0, 2.0, size=(N, D))
y = np.sin(1.5 * X[:, 0]) + 0.5 * np.cos(X[:, 1]) - 0.3 * X[:, 2] + 0.1 * rng.standard_normal(N)
Xt = rng.uniform(-2.5, 2.5, size=(NT, D))
Z = rng.uniform(-2.0, 2.0, size=(M, D))
q_mu = rng.standard_normal(M) * 0.7
L = np.tril(rng.standard_normal((M, M)) * 0.2, -1)
diag = rng.uniform(0.3, 1.0, size=M) * np.where(rng.uniform(size=M) < 0.3, -1.0, 1.0)  # free sign
L[np.diag_indices(M)] = diag
lengthscales = rng.uniform(0.6, 2.0, size=D)
outputscale = 1.3
constant = 0.25
noise = 0.07


class Model(gpytorch.models.ApproximateGP):
    def __init__(self, z):
        vd = gpytorch.variational.CholeskyVariationalDistribution(z.size(0))
        vs = gpytorch.variational.VariationalStrategy(self, z, vd, learn_inducing_locations=True)
        super().__init__(vs)
        self.mean_module = gpytorch.means.ConstantMean()
        self.covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel(ard_num_dims=z.size(1)))

    def forward(self, x):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


model = Model(torch.tensor(Z))
lik = gpytorch.likelihoods.GaussianLikelihood()
with torch.no_grad():
    vd = model.variational_strategy._variational_distribution
    # otherwise the first call re-initialises q(u) to the prior
    model.variational_strategy.variational_params_initialized.fill_(1)
    vd.variational_mean.copy_(torch.tensor(q_mu))
    vd.chol_variational_covar.copy_(torch.tensor(L))
    model.covar_module.base_kernel.lengthscale = torch.tensor(lengthscales).reshape(1, D)
    model.covar_module.outputscale = torch.tensor(outputscale)
    model.mean_module.constant.fill_(constant)
    lik.noise = torch.tensor([noise])

jitter = model.variational_strategy.jitter_val
Xtt, ytt = torch.tensor(X), torch.tensor(y)
model.train()
lik.train()
with torch.no_grad():
    mll = gpytorch.mlls.VariationalELBO(lik, model, num_data=N)
    elbo_full = mll(model(Xtt), ytt).item()
    elbo_batch = mll(model(Xtt[:NB]), ytt[:NB]).item()
    kl = model.variational_strategy.kl_divergence().item()
model.eval()
lik.eval()
with torch.no_grad():
    f = model(torch.tensor(Xt))
    yp = lik(f)
    f_mean, f_var = f.mean.numpy(), f.variance.numpy()
    y_var = yp.variance.numpy()

out = {
    "source": "tools/gp_svgp_fixture.py",
    "versions": {"torch": torch.__version__, "gpytorch": gpytorch.__version__},
    "x": X.tolist(),
    "y": y.tolist(),
    "x_test": Xt.tolist(),
    "inducing": model.variational_strategy.inducing_points.detach().numpy().tolist(),
    "q_mu": q_mu.tolist(),
    "q_sqrt": L.tolist(),
    "lengthscales": model.covar_module.base_kernel.lengthscale.detach().numpy().ravel().tolist(),
    "outputscale": model.covar_module.outputscale.item(),
    "constant": model.mean_module.constant.item(),
    "noise": lik.noise.item(),
    "jitter": jitter,
    "num_data": N,
    "batch_size": NB,
    "gpytorch_elbo_full": elbo_full,
    "gpytorch_elbo_batch": elbo_batch,
    "elbo_full_sum": elbo_full * N,
    "elbo_batch_sum": elbo_batch * N,
    "kl": kl,
    "pred_f_mean": f_mean.tolist(),
    "pred_f_var": f_var.tolist(),
    "pred_y_var": y_var.tolist(),
}
path = pathlib.Path(__file__).resolve().parent.parent / "crates/gp/tests/fixtures/svgp_gpytorch.json"
path.write_text(json.dumps(out, indent=1))
print(f"wrote {path}: elbo/N = {elbo_full:.10f}, kl = {kl:.10f}, jitter = {jitter}")
