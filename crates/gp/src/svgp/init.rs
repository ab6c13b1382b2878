//! Inducing-point initialisation from the training inputs: a seeded random subset, or k-means
//! (k-means++ seeding then Lloyd iterations), as GPflow's and GPyTorch's examples do.

use faer::{Mat, MatRef};
use rand::seq::index::sample;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// How the inducing inputs `Z` are initialised from the training inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InducingInit {
    /// k-means++ seeding then 10 Lloyd iterations (on at most 5000 sampled rows).
    #[default]
    Kmeans,
    /// A uniformly random subset of the rows.
    RandomSubset,
    /// i.i.d. standard normal (the thesis' GP-Q code; inputs are normalised there).
    StandardNormal,
}

/// `m` inducing inputs from the rows of `x [N, D]`. When `m > N` the extra points are data rows
/// perturbed by 1e-3 of the column standard deviation.
pub fn init_inducing<R: Rng + ?Sized>(
    x: MatRef<'_, f64>,
    m: usize,
    how: InducingInit,
    rng: &mut R,
) -> Mat<f64> {
    let (n, d) = (x.nrows(), x.ncols());
    if how == InducingInit::StandardNormal || n == 0 {
        return Mat::from_fn(m, d, |_, _| StandardNormal.sample(rng));
    }
    let mut sd = vec![0.0; d];
    for (k, s) in sd.iter_mut().enumerate() {
        let col = x.col(k);
        let mean = (0..n).map(|i| col[i]).sum::<f64>() / n as f64;
        let var = (0..n).map(|i| (col[i] - mean).powi(2)).sum::<f64>() / n as f64;
        *s = var.sqrt().max(1e-12);
    }
    if m >= n {
        let extra: Vec<usize> = (0..m - n).map(|_| rng.random_range(0..n)).collect();
        let mut z = Mat::zeros(m, d);
        for i in 0..m {
            let src = if i < n { i } else { extra[i - n] };
            for k in 0..d {
                let noise: f64 = if i < n {
                    0.0
                } else {
                    let e: f64 = StandardNormal.sample(rng);
                    1e-3 * sd[k] * e
                };
                z[(i, k)] = x[(src, k)] + noise;
            }
        }
        return z;
    }
    match how {
        InducingInit::RandomSubset => {
            let idx = sample(rng, n, m).into_vec();
            Mat::from_fn(m, d, |i, k| x[(idx[i], k)])
        }
        _ => kmeans(x, m, 10, rng),
    }
}

fn kmeans<R: Rng + ?Sized>(x: MatRef<'_, f64>, m: usize, iters: usize, rng: &mut R) -> Mat<f64> {
    let (n_all, d) = (x.nrows(), x.ncols());
    let rows: Vec<usize> = if n_all > 5000 {
        sample(rng, n_all, 5000).into_vec()
    } else {
        (0..n_all).collect()
    };
    let n = rows.len();
    let pts: Vec<Vec<f64>> = rows
        .iter()
        .map(|&i| (0..d).map(|k| x[(i, k)]).collect())
        .collect();
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>();
    // k-means++ seeding
    let mut centres: Vec<Vec<f64>> = vec![pts[rng.random_range(0..n)].clone()];
    let mut best: Vec<f64> = pts.iter().map(|p| dist2(p, &centres[0])).collect();
    while centres.len() < m {
        let total: f64 = best.iter().sum();
        let next = if total > 0.0 {
            let mut t = rng.random::<f64>() * total;
            let mut pick = n - 1;
            for (i, &b) in best.iter().enumerate() {
                if t < b {
                    pick = i;
                    break;
                }
                t -= b;
            }
            pick
        } else {
            rng.random_range(0..n)
        };
        centres.push(pts[next].clone());
        let c = centres.last().expect("just pushed");
        for (b, p) in best.iter_mut().zip(&pts) {
            *b = b.min(dist2(p, c));
        }
    }
    // Lloyd iterations
    let mut assign = vec![0usize; n];
    for _ in 0..iters {
        for (i, p) in pts.iter().enumerate() {
            let mut bi = 0;
            let mut bd = f64::INFINITY;
            for (j, c) in centres.iter().enumerate() {
                let dd = dist2(p, c);
                if dd < bd {
                    bd = dd;
                    bi = j;
                }
            }
            assign[i] = bi;
        }
        let mut sums = vec![vec![0.0; d]; m];
        let mut counts = vec![0usize; m];
        for (i, p) in pts.iter().enumerate() {
            counts[assign[i]] += 1;
            for k in 0..d {
                sums[assign[i]][k] += p[k];
            }
        }
        for j in 0..m {
            if counts[j] > 0 {
                for k in 0..d {
                    centres[j][k] = sums[j][k] / counts[j] as f64;
                }
            }
        }
    }
    Mat::from_fn(m, d, |i, k| centres[i][k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn kmeans_finds_separated_clusters_and_is_seeded() {
        let x = Mat::from_fn(60, 2, |i, k| {
            (i / 20) as f64 * 10.0 + 0.01 * ((i * 7 + k) % 5) as f64
        });
        let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let z1 = init_inducing(x.as_ref(), 3, InducingInit::Kmeans, &mut r1);
        let z2 = init_inducing(x.as_ref(), 3, InducingInit::Kmeans, &mut r2);
        assert_eq!(z1, z2);
        let mut c: Vec<f64> = (0..3).map(|i| z1[(i, 0)]).collect();
        c.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (j, v) in c.iter().enumerate() {
            assert!((v - 10.0 * j as f64).abs() < 0.1, "{c:?}");
        }
        let z = init_inducing(x.as_ref(), 70, InducingInit::RandomSubset, &mut r1);
        assert_eq!(z.nrows(), 70);
    }
}
