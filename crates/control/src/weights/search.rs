//! Bounded scalar searches used by the temperature rules.
//!
//! The CoRL 2022 code called `scipy.optimize.minimize_scalar(method="brent", bounds=...)`, which
//! silently ignores `bounds` with its SciPy version; here every search stays inside its interval.

/// Minimise `f` over `x ∈ [lo, hi]`: a coarse grid of `grid` points locates the best basin (so a
/// multimodal objective does not trap the search at an edge), then golden-section search refines
/// it between the neighbouring grid points. Returns `(x*, f(x*))`; `x*` always lies in `[lo, hi]`.
pub fn minimize_bounded(
    f: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    grid: usize,
    tol: f64,
) -> (f64, f64) {
    let grid = grid.max(3);
    let h = (hi - lo) / (grid - 1) as f64;
    let mut best_i = 0;
    let mut best_f = f64::INFINITY;
    for i in 0..grid {
        let v = f(lo + h * i as f64);
        if v < best_f {
            best_f = v;
            best_i = i;
        }
    }
    let a = lo + h * best_i.saturating_sub(1) as f64;
    let b = (lo + h * (best_i + 1) as f64).min(hi);
    let (x, fx) = golden_section(&f, a, b, tol);
    let x0 = lo + h * best_i as f64;
    if fx <= best_f {
        (x, fx)
    } else {
        (x0, best_f)
    }
}

/// Golden-section search for the minimum of a unimodal `f` on `[a, b]`.
pub fn golden_section(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    let mut it = 0;
    while (b - a).abs() > tol && it < 200 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
        it += 1;
    }
    if fc < fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

/// Root of a monotone `g` on `[lo, hi]` by bisection; if `g` does not change sign, the endpoint
/// with the smaller `|g|` is returned (the bounded answer).
pub fn bisect_bounded(g: impl Fn(f64) -> f64, lo: f64, hi: f64, tol: f64) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let (mut ga, gb) = (g(a), g(b));
    if ga == 0.0 {
        return a;
    }
    if gb == 0.0 {
        return b;
    }
    if ga.signum() == gb.signum() {
        return if ga.abs() <= gb.abs() { a } else { b };
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let gm = g(m);
        if gm == 0.0 || (b - a).abs() < tol {
            return m;
        }
        if gm.signum() == ga.signum() {
            a = m;
            ga = gm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_finds_quadratic_minimum_and_respects_bounds() {
        let (x, fx) = minimize_bounded(|x| (x - 0.3).powi(2), -2.0, 2.0, 9, 1e-10);
        assert!((x - 0.3).abs() < 1e-6 && fx < 1e-10);
        // minimum outside the interval: stays on the bound
        let (x, _) = minimize_bounded(|x| (x - 5.0).powi(2), -2.0, 2.0, 9, 1e-10);
        assert!(x <= 2.0 && (x - 2.0).abs() < 1e-6);
    }

    #[test]
    fn bisection_root_and_unbracketed_case() {
        let r = bisect_bounded(|x| x * x - 2.0, 0.0, 3.0, 1e-12);
        assert!((r - 2f64.sqrt()).abs() < 1e-9);
        assert_eq!(bisect_bounded(|x| x + 10.0, 0.0, 1.0, 1e-9), 0.0);
    }
}
