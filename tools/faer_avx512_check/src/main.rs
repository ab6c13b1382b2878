use faer::{Mat, Par};
use std::time::Instant;
fn main() {
    let n = 512;
    let a = Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0);
    let b = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 2) % 13) as f64 / 13.0);
    let mut c = Mat::<f64>::zeros(n, n);
    let mut best = f64::MAX;
    for _ in 0..30 {
        let t = Instant::now();
        faer::linalg::matmul::matmul(c.as_mut(), faer::Accum::Replace, a.as_ref(), b.as_ref(), 1.0, Par::Seq);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("gemm 512: {:.3} ms, {:.1} GFLOP/s", best * 1e3, 2.0 * (n as f64).powi(3) / best / 1e9);
    let spd = &a * a.transpose() + Mat::<f64>::identity(n, n) * (n as f64);
    let mut best = f64::MAX;
    for _ in 0..30 {
        let t = Instant::now();
        let l = spd.llt(faer::Side::Lower).unwrap();
        std::hint::black_box(&l);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("chol 512: {:.3} ms", best * 1e3);
    let k = Mat::<f64>::from_fn(n, 128, |i, j| ((i * 3 + j) % 7) as f64);
    let l = spd.llt(faer::Side::Lower).unwrap();
    let lm = l.L().to_owned();
    let mut best = f64::MAX;
    for _ in 0..30 {
        let mut x = k.clone();
        let t = Instant::now();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(lm.as_ref(), x.as_mut(), Par::Seq);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("trsm 512x128: {:.3} ms", best * 1e3);
}
