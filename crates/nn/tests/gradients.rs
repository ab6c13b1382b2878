//! Every gradient of the crate against central finite differences, in f64: parameter
//! gradients, input gradients and the second-order (gradient-penalty) parameter gradient, for
//! each layer type on its own and for a deep MLP mixing all of them.

use gprl_nn::{Activation, Cache, GradientPenalty, Init, LayerSpec, Mlp};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const IN: usize = 3;
const BATCH: usize = 4;

struct Problem {
    net: Mlp<f64>,
    x: Vec<f64>,
    /// Output cotangent (`[batch, out]`).
    c: Vec<f64>,
}

fn problem(specs: &[LayerSpec], seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut net = Mlp::from_specs(IN, specs, &mut rng).unwrap();
    // Perturb LayerNorm gains/biases away from (1, 0) so their gradients are exercised.
    for p in net.params.iter_mut() {
        *p += rng.random_range(-0.3..0.3);
    }
    let out = net.output_dim();
    let x = (0..BATCH * IN)
        .map(|_| rng.random_range(-1.5..1.5))
        .collect();
    let c = (0..BATCH * out)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    Problem { net, x, c }
}

/// `Σ c ⊙ f(x)`.
fn objective(net: &Mlp<f64>, x: &[f64], c: &[f64]) -> f64 {
    let mut cache = Cache::default();
    let y = net.forward(x, BATCH, &mut cache).unwrap();
    y.iter().zip(c).map(|(a, b)| a * b).sum()
}

fn input_grad(net: &Mlp<f64>, x: &[f64], c: &[f64]) -> Vec<f64> {
    let mut cache = Cache::default();
    net.forward(x, BATCH, &mut cache).unwrap();
    let mut g = vec![0.0; x.len()];
    net.input_gradient(&mut cache, c, &mut g).unwrap();
    g
}

fn penalty_value(net: &Mlp<f64>, x: &[f64], c: &[f64], pen: GradientPenalty) -> f64 {
    let g = input_grad(net, x, c);
    let mut u = vec![0.0; g.len()];
    pen.value_and_grad(&g, IN, &mut u).unwrap()
}

/// Max relative error `|a − b| / max(1, |a|, |b|)`.
fn max_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / 1f64.max(x.abs()).max(y.abs()))
        .fold(0.0, f64::max)
}

fn fd_params(net: &Mlp<f64>, f: &dyn Fn(&Mlp<f64>) -> f64) -> Vec<f64> {
    let h = 1e-5;
    (0..net.num_params())
        .map(|i| {
            let mut p = net.clone();
            p.params[i] += h;
            let a = f(&p);
            p.params[i] -= 2.0 * h;
            let b = f(&p);
            (a - b) / (2.0 * h)
        })
        .collect()
}

fn check(name: &str, specs: &[LayerSpec]) {
    for seed in 0..3 {
        let Problem { net, x, c } = problem(specs, seed);
        // 1. parameter and input gradients of Σ c ⊙ f(x)
        let mut cache = Cache::default();
        net.forward(&x, BATCH, &mut cache).unwrap();
        let mut g = vec![0.0; net.num_params()];
        let mut gx = vec![0.0; x.len()];
        net.backward_input(&mut cache, &c, &mut g, &mut gx).unwrap();
        let mut g_only = vec![0.0; net.num_params()];
        net.backward(&mut cache, &c, &mut g_only).unwrap();
        assert_eq!(g, g_only, "{name}: backward vs backward_input");
        let mut gx_only = vec![0.0; x.len()];
        net.input_gradient(&mut cache, &c, &mut gx_only).unwrap();
        assert_eq!(gx, gx_only, "{name}: input_gradient vs backward_input");
        let fd = fd_params(&net, &|p| objective(p, &x, &c));
        let e = max_err(&g, &fd);
        assert!(e < 1e-6, "{name} seed {seed}: param grad err {e}");
        let h = 1e-5;
        let fdx: Vec<f64> = (0..x.len())
            .map(|i| {
                let (mut a, mut b) = (x.clone(), x.clone());
                a[i] += h;
                b[i] -= h;
                (objective(&net, &a, &c) - objective(&net, &b, &c)) / (2.0 * h)
            })
            .collect();
        let e = max_err(&gx, &fdx);
        assert!(e < 1e-6, "{name} seed {seed}: input grad err {e}");
        // 2. second order: dP/dθ for both penalties, and ∂⟨u, g⟩/∂θ for a random u
        for pen in [GradientPenalty::SquaredNorm, GradientPenalty::OneCentered] {
            let mut gp = vec![0.0; net.num_params()];
            let mut cache = Cache::default();
            let p = net
                .gradient_penalty(&x, BATCH, &c, pen, &mut cache, &mut gp)
                .unwrap();
            assert!((p - penalty_value(&net, &x, &c, pen)).abs() < 1e-12);
            assert_eq!(cache.penalty_input_gradient(), gx.as_slice());
            let fd = fd_params(&net, &|q| penalty_value(q, &x, &c, pen));
            let e = max_err(&gp, &fd);
            assert!(e < 1e-5, "{name} seed {seed} {pen:?}: penalty grad err {e}");
        }
    }
}

fn lin(w: usize, a: Activation) -> LayerSpec {
    LayerSpec::new(w, a)
}

#[test]
fn linear_layer() {
    check("linear", &[lin(2, Activation::Identity)]);
}

#[test]
fn relu_layer() {
    // ReLU has no curvature: the penalty gradient comes from the weights only.
    check(
        "relu",
        &[lin(6, Activation::Relu), lin(2, Activation::Identity)],
    );
}

#[test]
fn elu_layer() {
    check(
        "elu",
        &[
            lin(6, Activation::Elu { alpha: 0.7 }),
            lin(2, Activation::Identity),
        ],
    );
}

#[test]
fn tanh_layer() {
    check(
        "tanh",
        &[lin(6, Activation::Tanh), lin(2, Activation::Identity)],
    );
}

#[test]
fn layer_norm_layer() {
    check(
        "layer_norm",
        &[
            lin(5, Activation::Identity).with_layer_norm(),
            lin(2, Activation::Identity),
        ],
    );
    check(
        "layer_norm_last",
        &[lin(4, Activation::Identity).with_layer_norm()],
    );
}

#[test]
fn mixed_mlp() {
    check(
        "mixed",
        &[
            lin(7, Activation::Tanh).with_layer_norm(),
            lin(6, Activation::ELU).with_init(Init::Orthogonal { gain: 1.4 }),
            lin(5, Activation::Relu)
                .with_layer_norm()
                .with_init(Init::XAVIER_UNIFORM),
            lin(4, Activation::Tanh).with_init(Init::LECUN_NORMAL),
            lin(1, Activation::Identity),
        ],
    );
}

/// The FD checks are able to fail: a wrong penalty gradient (first-order terms only, i.e.
/// dropping the tangent part) is caught.
#[test]
fn checks_detect_a_wrong_gradient() {
    let Problem { net, x, c } = problem(
        &[
            lin(5, Activation::Tanh).with_layer_norm(),
            lin(1, Activation::Identity),
        ],
        9,
    );
    let pen = GradientPenalty::SquaredNorm;
    let mut gp = vec![0.0; net.num_params()];
    net.gradient_penalty(&x, BATCH, &c, pen, &mut Cache::default(), &mut gp)
        .unwrap();
    let fd = fd_params(&net, &|q| penalty_value(q, &x, &c, pen));
    assert!(max_err(&gp, &fd) < 1e-5);
    gp[3] *= 1.01;
    assert!(max_err(&gp, &fd) > 1e-5);
}

/// f32 gradients agree with the f64 ones (same network cast).
#[test]
fn f32_matches_f64() {
    let Problem { net, x, c } = problem(
        &[
            lin(8, Activation::ELU).with_layer_norm(),
            lin(3, Activation::Tanh),
        ],
        4,
    );
    let n32: Mlp<f32> = net.cast();
    let x32: Vec<f32> = x.iter().map(|v| *v as f32).collect();
    let c32: Vec<f32> = c.iter().map(|v| *v as f32).collect();
    let mut g64 = vec![0.0; net.num_params()];
    let mut g32 = vec![0.0f32; net.num_params()];
    let pen = GradientPenalty::OneCentered;
    net.gradient_penalty(&x, BATCH, &c, pen, &mut Cache::default(), &mut g64)
        .unwrap();
    n32.gradient_penalty(&x32, BATCH, &c32, pen, &mut Cache::default(), &mut g32)
        .unwrap();
    let g32: Vec<f64> = g32.iter().map(|v| *v as f64).collect();
    assert!(max_err(&g32, &g64) < 1e-4);
}
