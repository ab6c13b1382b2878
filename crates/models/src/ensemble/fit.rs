//! Training: standardise, split a holdout, bootstrap each member, minimise the PETS Gaussian
//! NLL with Adam, stop early on the holdout MSE.

use std::time::Instant;

use gprl_nn::{Activation, Adam, Cache, LayerSpec, Mlp};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::EnsembleConfig;
use super::predict::{member_forward, sigmoid, softplus};
use super::state::{EnsembleFit, Member};
use crate::data::Transitions;
use crate::error::{ModelError, Result};
use crate::gp_dynamics::{check_data_dims, config_invalid as invalid, Standardiser};
use crate::model::FitSummary;

/// One member's training state.
struct Trainer {
    member: Member,
    adam: Adam<f64>,
    adam_lv: Adam<f64>,
    idx: Vec<usize>,
    best: Option<(f64, Member)>,
}

pub(super) fn fit(
    cfg: &EnsembleConfig,
    data: &Transitions,
    rng: &mut ChaCha8Rng,
) -> Result<(EnsembleFit, FitSummary)> {
    let start = Instant::now();
    cfg.validate()?;
    let enc = &cfg.encoding;
    check_data_dims(enc, data)?;
    data.validate()?;
    let n = data.len();
    if n == 0 {
        return Err(invalid(
            "data",
            "0 transitions",
            "needs at least one transition",
        ));
    }
    let (d, ds) = (enc.input_dim(), enc.state_dim);
    let mut x = enc.encode_batch(&data.states, &data.actions);
    let mut y = enc.deltas(data);
    let x_scale = Standardiser::fit(&x, d);
    let y_scale = Standardiser::fit(&y, ds);
    x_scale.apply_rows(&mut x);
    y_scale.apply_rows(&mut y);

    // holdout split
    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(rng);
    let n_hold = (cfg.holdout_ratio * n as f64).floor() as usize;
    let n_hold = if n_hold >= 1 && n - n_hold >= 1 {
        n_hold
    } else {
        0
    };
    let (hold, train) = perm.split_at(n_hold);
    let hold_x: Vec<f64> = hold
        .iter()
        .flat_map(|&i| x[i * d..(i + 1) * d].to_vec())
        .collect();
    let hold_y: Vec<f64> = hold
        .iter()
        .flat_map(|&i| y[i * ds..(i + 1) * ds].to_vec())
        .collect();

    let mut specs: Vec<LayerSpec> = cfg
        .hidden
        .iter()
        .map(|&h| LayerSpec::new(h, cfg.activation))
        .collect();
    specs.push(LayerSpec::new(2 * ds, Activation::Identity));
    let mut trainers = Vec::with_capacity(cfg.members);
    for _ in 0..cfg.members {
        let net = Mlp::<f64>::from_specs(d, &specs, rng)?;
        let idx = if cfg.bootstrap {
            (0..train.len())
                .map(|_| train[rng.random_range(0..train.len())])
                .collect()
        } else {
            train.to_vec()
        };
        trainers.push(Trainer {
            adam: Adam::new(net.num_params(), cfg.lr),
            adam_lv: Adam::new(2 * ds, cfg.lr),
            member: Member {
                net,
                max_lv: vec![cfg.init_max_logvar; ds],
                min_lv: vec![cfg.init_min_logvar; ds],
            },
            idx,
            best: None,
        });
    }

    let mut cache = Cache::default();
    let mut bx = Vec::new();
    let mut by = Vec::new();
    let mut dout = Vec::new();
    let mut grad = Vec::new();
    let mut since_improved = 0;
    let mut epochs = 0;
    let mut last_loss = f64::NAN;
    for _ in 0..cfg.epochs {
        epochs += 1;
        let mut epoch_loss = 0.0;
        let mut epoch_batches = 0usize;
        for t in &mut trainers {
            t.idx.shuffle(rng);
            for lo in (0..t.idx.len()).step_by(cfg.batch_size) {
                let hi = (lo + cfg.batch_size).min(t.idx.len());
                let b = hi - lo;
                bx.clear();
                by.clear();
                for &i in &t.idx[lo..hi] {
                    bx.extend_from_slice(&x[i * d..(i + 1) * d]);
                    by.extend_from_slice(&y[i * ds..(i + 1) * ds]);
                }
                let loss = step(cfg, t, &bx, &by, b, &mut cache, &mut dout, &mut grad)?;
                epoch_loss += loss;
                epoch_batches += 1;
            }
        }
        last_loss = epoch_loss / epoch_batches.max(1) as f64;
        if !last_loss.is_finite() {
            return Err(ModelError::Diverged {
                model: "ensemble",
                detail: format!("training loss {last_loss} at epoch {epochs}"),
            });
        }
        if n_hold == 0 {
            continue;
        }
        let mut improved = false;
        let mut mu = vec![0.0; n_hold * ds];
        for t in &mut trainers {
            member_forward(&t.member, &hold_x, n_hold, &mut cache, &mut mu, None)?;
            let mse = mu
                .iter()
                .zip(&hold_y)
                .map(|(m, y)| (m - y) * (m - y))
                .sum::<f64>()
                / mu.len() as f64;
            let better = match &t.best {
                None => true,
                Some((b, _)) => (b - mse) / b.abs().max(1e-12) > 0.01,
            };
            if better && mse.is_finite() {
                t.best = Some((mse, t.member.clone()));
                improved = true;
            }
        }
        if improved {
            since_improved = 0;
        } else {
            since_improved += 1;
            if since_improved >= cfg.patience {
                break;
            }
        }
    }
    let members: Vec<Member> = trainers
        .into_iter()
        .map(|t| t.best.map_or(t.member, |(_, m)| m))
        .collect();

    // mean aleatoric variance on the training inputs
    let mut noise_var = vec![0.0; ds];
    let mut mu = vec![0.0; n * ds];
    let mut lv = vec![0.0; n * ds];
    for m in &members {
        member_forward(m, &x, n, &mut cache, &mut mu, Some(&mut lv))?;
        for (i, l) in lv.iter().enumerate() {
            noise_var[i % ds] += l.exp() / (n * members.len()) as f64;
        }
    }
    for (v, s) in noise_var.iter_mut().zip(&y_scale.std) {
        *v *= s * s;
    }
    let fit = EnsembleFit {
        encoding: enc.clone(),
        x_scale,
        y_scale,
        members,
        noise_var,
    };
    let summary = FitSummary {
        objective: last_loss,
        iterations: epochs,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((fit, summary))
}

/// One Adam step of a member on a minibatch (`bx [B, D]`, `by [B, d_s]`); returns the batch
/// loss `mean_{n,o} [(μ − y)² e^{−lv} + lv] + c (Σ max − Σ min)`.
#[allow(clippy::too_many_arguments)]
fn step(
    cfg: &EnsembleConfig,
    t: &mut Trainer,
    bx: &[f64],
    by: &[f64],
    b: usize,
    cache: &mut Cache<f64>,
    dout: &mut Vec<f64>,
    grad: &mut Vec<f64>,
) -> Result<f64> {
    let m = &mut t.member;
    let ds = m.max_lv.len();
    let out = m.net.forward(bx, b, cache)?;
    let mut dmax = vec![0.0; ds];
    let mut dmin = vec![0.0; ds];
    let mut loss = gaussian_nll(out, by, &m.max_lv, &m.min_lv, dout, &mut dmax, &mut dmin);
    let c = cfg.logvar_bound_coef;
    loss += c * (m.max_lv.iter().sum::<f64>() - m.min_lv.iter().sum::<f64>());
    grad.clear();
    grad.resize(m.net.num_params(), 0.0);
    m.net.backward(cache, dout, grad)?;
    if cfg.weight_decay > 0.0 {
        for (g, p) in grad.iter_mut().zip(&m.net.params) {
            *g += cfg.weight_decay * p;
        }
    }
    t.adam.step(&mut m.net.params, grad)?;
    let mut lv_params: Vec<f64> = m.max_lv.iter().chain(&m.min_lv).copied().collect();
    let lv_grad: Vec<f64> = dmax
        .iter()
        .map(|g| g + c)
        .chain(dmin.iter().map(|g| g - c))
        .collect();
    t.adam_lv.step(&mut lv_params, &lv_grad)?;
    m.max_lv.copy_from_slice(&lv_params[..ds]);
    m.min_lv.copy_from_slice(&lv_params[ds..]);
    Ok(loss)
}

/// PETS' loss `mean_{n,o} [(μ − y)² e^{−lv} + lv]` of network outputs `out` (`[B, 2 d_s]`:
/// means, raw log-variances) against `y` (`[B, d_s]`) under the soft bounds `max`, `min`, and
/// its gradients: `dout` (`[B, 2 d_s]`, overwritten), `dmax` and `dmin` (`[d_s]`, overwritten).
pub(super) fn gaussian_nll(
    out: &[f64],
    y: &[f64],
    max: &[f64],
    min: &[f64],
    dout: &mut Vec<f64>,
    dmax: &mut [f64],
    dmin: &mut [f64],
) -> f64 {
    let ds = max.len();
    let b = y.len() / ds;
    dout.clear();
    dout.resize(b * 2 * ds, 0.0);
    dmax.iter_mut().for_each(|g| *g = 0.0);
    dmin.iter_mut().for_each(|g| *g = 0.0);
    let scale = 1.0 / (b * ds) as f64;
    let mut loss = 0.0;
    for r in 0..b {
        for o in 0..ds {
            let mu = out[r * 2 * ds + o];
            let raw = out[r * 2 * ds + ds + o];
            let (mx, mn) = (max[o], min[o]);
            let u = mx - raw;
            let l1 = mx - softplus(u);
            let lv = mn + softplus(l1 - mn);
            let e = mu - y[r * ds + o];
            let inv = (-lv).exp();
            loss += scale * (e * e * inv + lv);
            dout[r * 2 * ds + o] = scale * 2.0 * e * inv;
            let g_lv = scale * (1.0 - e * e * inv);
            // lv = mn + sp(l1 − mn): ∂lv/∂l1 = σ(l1 − mn), ∂lv/∂mn = 1 − σ(l1 − mn);
            // l1 = mx − sp(mx − raw): ∂l1/∂raw = σ(u), ∂l1/∂mx = 1 − σ(u).
            let s2 = sigmoid(l1 - mn);
            let s1 = sigmoid(u);
            let g_l1 = g_lv * s2;
            dout[r * 2 * ds + ds + o] = g_l1 * s1;
            dmax[o] += g_l1 * (1.0 - s1);
            dmin[o] += g_lv * (1.0 - s2);
        }
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic gradients of the bounded Gaussian NLL against central differences.
    #[test]
    fn gaussian_nll_gradients_match_finite_differences() {
        let out = [0.3, -0.2, 0.4, -3.0, 1.1, 0.0, -9.5, 0.7];
        let y = [0.1, 0.5, 0.9, -0.4];
        let (max, min) = ([0.5, 0.2], [-10.0, -8.0]);
        let (mut dout, mut dmax, mut dmin) = (Vec::new(), [0.0; 2], [0.0; 2]);
        gaussian_nll(&out, &y, &max, &min, &mut dout, &mut dmax, &mut dmin);
        let f = |o: &[f64], mx: &[f64], mn: &[f64]| {
            let (mut d, mut a, mut b) = (Vec::new(), [0.0; 2], [0.0; 2]);
            gaussian_nll(o, &y, mx, mn, &mut d, &mut a, &mut b)
        };
        let h = 1e-6;
        for i in 0..out.len() {
            let (mut p, mut m) = (out, out);
            p[i] += h;
            m[i] -= h;
            let fd = (f(&p, &max, &min) - f(&m, &max, &min)) / (2.0 * h);
            assert!((fd - dout[i]).abs() < 1e-7, "out[{i}]: {fd} vs {}", dout[i]);
        }
        for o in 0..2 {
            let (mut p, mut m) = (max, max);
            p[o] += h;
            m[o] -= h;
            let fd = (f(&out, &p, &min) - f(&out, &m, &min)) / (2.0 * h);
            assert!((fd - dmax[o]).abs() < 1e-7, "max[{o}]: {fd} vs {}", dmax[o]);
            let (mut p, mut m) = (min, min);
            p[o] += h;
            m[o] -= h;
            let fd = (f(&out, &max, &p) - f(&out, &max, &m)) / (2.0 * h);
            assert!((fd - dmin[o]).abs() < 1e-7, "min[{o}]: {fd} vs {}", dmin[o]);
        }
    }
}
