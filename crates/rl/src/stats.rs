//! One-tailed Wilcoxon rank-sum (Mann-Whitney U) test, matching
//! `scipy.stats.mannwhitneyu(x, y, alternative='greater', use_continuity=True)`.
//!
//! The thesis (section 3.5.2) tests H_A: E\[G_agent\] > E\[G_random\] with this test on the returns.
//! `Exact` uses the null distribution of U (no ties; computed with the Mann-Whitney recurrence in
//! probabilities, so it is exact up to rounding for any sizes, including equal ones where statrs
//! is wrong); `Asymptotic` uses the normal approximation with tie correction and continuity
//! correction; `Auto` picks like scipy: exact when one sample has ≤ 8 values and there are no ties.
//! Reference values: `tests/fixtures/ranksum.json` from `tools/rl_ranksum_fixture.py`.

use crate::error::{Result, RlError};

/// How the p-value is computed (scipy's `method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Exact null distribution (no ties allowed).
    Exact,
    /// Normal approximation with tie and continuity correction.
    Asymptotic,
    /// scipy's rule: exact if min(n1, n2) <= 8 and no ties, else asymptotic.
    Auto,
}

/// Result of [`mann_whitney_greater`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RankSum {
    /// U statistic of the first sample, `R1 - n1 (n1 + 1) / 2`.
    pub u: f64,
    /// One-tailed p-value for "x is stochastically greater than y".
    pub p_value: f64,
    /// The method actually used (never `Auto`).
    pub method: Method,
}

/// Average ranks (1-based) of `v` and the tie-group sizes.
fn rank_average(v: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let n = v.len();
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut ranks = vec![0.0; n];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && v[idx[j]] == v[idx[i]] {
            j += 1;
        }
        // positions i..j (0-based) share the average rank of (i+1 .. j)
        let r = (i + 1 + j) as f64 / 2.0;
        for &k in &idx[i..j] {
            ranks[k] = r;
        }
        ties.push(j - i);
        i = j;
    }
    (ranks, ties)
}

/// Survival function P(U >= u) of the exact null distribution of U for sizes (n1, n2).
///
/// pmf via the recurrence p(n1, n2, k) = n1/(n1+n2) p(n1-1, n2, k-n2) + n2/(n1+n2) p(n1, n2-1, k).
pub fn exact_sf(u: f64, n1: usize, n2: usize) -> f64 {
    let umax = n1 * n2;
    // table over (a = 0..=n1) for current b; iterate b = 0..=n2.
    // prev[a][k] = p(a, b-1, k); cur[a][k] = p(a, b, k).
    let width = umax + 1;
    let mut prev = vec![0.0f64; (n1 + 1) * width];
    // b = 0: U = 0 with probability 1 for all a.
    for a in 0..=n1 {
        prev[a * width] = 1.0;
    }
    for b in 1..=n2 {
        let mut cur = vec![0.0f64; (n1 + 1) * width];
        cur[0] = 1.0; // a = 0
        for a in 1..=n1 {
            let wa = a as f64 / (a + b) as f64;
            let wb = b as f64 / (a + b) as f64;
            for k in 0..=(a * b) {
                let mut p = wb * prev[a * width + k];
                if k >= b {
                    p += wa * cur[(a - 1) * width + k - b];
                }
                cur[a * width + k] = p;
            }
        }
        prev = cur;
    }
    let pmf = &prev[n1 * width..(n1 + 1) * width];
    let kmin = u.ceil().max(0.0) as usize;
    if kmin > umax {
        return 0.0;
    }
    // sum the smaller tail for accuracy
    let upper: f64 = pmf[kmin..].iter().sum();
    let lower: f64 = pmf[..kmin].iter().sum();
    if upper <= 0.5 {
        upper
    } else {
        1.0 - lower
    }
}

/// erfc(x) to ~1e-15 relative: positive series for erf when x < 3, Lentz continued fraction else.
fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 3.0 {
        // erf(x) = 2/sqrt(pi) exp(-x^2) sum_n 2^n x^(2n+1) / (1*3*...*(2n+1))
        let mut term = x;
        let mut sum = x;
        let x2 = x * x;
        let mut n = 0.0;
        while term > 1e-17 * sum {
            n += 1.0;
            term *= 2.0 * x2 / (2.0 * n + 1.0);
            sum += term;
        }
        1.0 - 2.0 / std::f64::consts::PI.sqrt() * (-x2).exp() * sum
    } else {
        // erfc(x) = exp(-x^2)/sqrt(pi) * 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + ...))))
        let tiny = 1e-300;
        let mut f = x;
        let mut c = x;
        let mut d = 0.0;
        for k in 1..200 {
            let a = k as f64 / 2.0;
            d = x + a * d;
            d = if d.abs() < tiny { tiny } else { d };
            c = x + a / c;
            c = if c.abs() < tiny { tiny } else { c };
            d = 1.0 / d;
            let delta = c * d;
            f *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (-x * x).exp() / std::f64::consts::PI.sqrt() / f
    }
}

/// Standard normal survival function P(Z > z).
pub fn normal_sf(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// One-tailed Mann-Whitney U test: is `x` stochastically greater than `y`?
///
/// Errors on an empty sample, non-finite values, `Exact` with ties, or (asymptotic) zero variance
/// (all values equal).
pub fn mann_whitney_greater(x: &[f64], y: &[f64], method: Method) -> Result<RankSum> {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return Err(RlError::Stats {
            what: format!("empty sample (n1 = {n1}, n2 = {n2})"),
        });
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(RlError::Stats {
            what: "non-finite value in sample".into(),
        });
    }
    let xy: Vec<f64> = x.iter().chain(y).copied().collect();
    let (ranks, ties) = rank_average(&xy);
    let r1: f64 = ranks[..n1].iter().sum();
    let u = r1 - (n1 * (n1 + 1)) as f64 / 2.0;
    let has_ties = ties.iter().any(|&t| t > 1);
    let method = match method {
        Method::Auto => {
            if (n1 > 8 && n2 > 8) || has_ties {
                Method::Asymptotic
            } else {
                Method::Exact
            }
        }
        m => m,
    };
    let p = match method {
        Method::Exact => {
            if has_ties {
                return Err(RlError::Stats {
                    what: "exact method requires no ties".into(),
                });
            }
            exact_sf(u, n1, n2)
        }
        _ => {
            let n = (n1 + n2) as f64;
            let (f1, f2) = (n1 as f64, n2 as f64);
            let mu = f1 * f2 / 2.0;
            let tie_term: f64 = ties.iter().map(|&t| (t as f64).powi(3) - t as f64).sum();
            let var = f1 * f2 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
            if !(var > 0.0) {
                return Err(RlError::Stats {
                    what: "zero variance (all values equal)".into(),
                });
            }
            let z = (u - mu - 0.5) / var.sqrt();
            normal_sf(z)
        }
    };
    Ok(RankSum {
        u,
        p_value: p.clamp(0.0, 1.0),
        method,
    })
}

/// Mean and sample standard deviation (ddof = 0 as numpy's default `np.std`, which the thesis
/// tables use); `(NaN, NaN)` for an empty slice.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_sf_known_values() {
        assert!((normal_sf(0.0) - 0.5).abs() < 1e-15);
        assert!((normal_sf(1.959963984540054) - 0.025).abs() < 1e-14);
        assert!((normal_sf(5.0) / 2.866515718791939e-07 - 1.0).abs() < 1e-12);
        assert!((normal_sf(-1.0) - 0.8413447460685429).abs() < 1e-14);
    }

    #[test]
    fn exact_pmf_sums_to_one_and_is_symmetric() {
        // P(U >= 0) = 1; symmetry: P(U >= k) = P(U <= n1 n2 - k)
        assert!((exact_sf(0.0, 6, 6) - 1.0).abs() < 1e-14);
        for k in 0..=36 {
            let upper = exact_sf(k as f64, 6, 6);
            let lower = 1.0 - exact_sf((36 - k + 1) as f64, 6, 6);
            assert!((upper - lower).abs() < 1e-13, "k = {k}");
        }
        // Fully separated 3 vs 3: P(U >= 9) = 1 / C(6, 3) = 0.05
        assert!((exact_sf(9.0, 3, 3) - 0.05).abs() < 1e-15);
    }

    #[test]
    fn errors_on_bad_input() {
        assert!(mann_whitney_greater(&[], &[1.0], Method::Auto).is_err());
        assert!(mann_whitney_greater(&[1.0, 1.0], &[1.0], Method::Exact).is_err());
        assert!(mann_whitney_greater(&[1.0, 1.0], &[1.0], Method::Asymptotic).is_err());
        assert!(mann_whitney_greater(&[f64::NAN], &[1.0], Method::Auto).is_err());
    }
}
