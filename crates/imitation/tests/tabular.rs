//! The tabular CSIL experiment against closed forms, its own invariants and the reference
//! values: the implementation notes' table (the notebook re-run on CPU, three decimals, nominal
//! columns) and every cell of the notebook re-run with JAX 0.10.2 by
//! `tools/csil_tabular_reference.py` (`gprl_imitation::tabular::table::jax_rerun`).

use std::sync::OnceLock;

use gprl_imitation::tabular::demos::{simulate, DemoRng};
use gprl_imitation::tabular::table::{jax_rerun, reference, run_task};
use gprl_imitation::tabular::{
    bc, evaluate, expert, gail, soft, soft_bellman_residual, soft_value_iteration, tabular_table,
    Mdp, Method, Setting, SoftPolicyIteration, TabularConfig, TabularTable, Task, Wind,
};

/// The default table (seed 0, Threefry draws), computed once for every test of this file.
fn table() -> &'static TabularTable {
    static TABLE: OnceLock<TabularTable> = OnceLock::new();
    TABLE.get_or_init(|| tabular_table(&TabularConfig::default()).expect("the tabular table"))
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Two states that swap whatever the action: `V(s) = m_s + γ V(1 − s)` with
/// `m_s = α log Σ_a p(a | s) e^{r(s, a)/α}`, so `V = (m_s + γ m_{1−s}) / (1 − γ²)` and
/// `π(a | s) ∝ p(a | s) e^{r(s, a)/α}`; and one state with a self-loop,
/// `V = α log Σ_a p(a) e^{r(a)/α} / (1 − γ)`.
#[test]
fn soft_value_iteration_matches_closed_forms() {
    let (alpha, gamma) = (0.5, 0.9);
    let reward = vec![1.0, -0.5, 0.3, 2.0];
    let prior = vec![0.3, 0.7, 0.6, 0.4];
    let swap = vec![0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0];
    let mdp = Mdp::new(2, 2, gamma, reward.clone(), swap, vec![1.0, 0.0]).unwrap();
    let svi = soft_value_iteration(&mdp, &reward, &prior, alpha, 1e-14, 10_000).unwrap();
    let m = |s: usize| {
        alpha
            * (0..2)
                .map(|a| prior[2 * s + a] * (reward[2 * s + a] / alpha).exp())
                .sum::<f64>()
                .ln()
    };
    let v = [
        (m(0) + gamma * m(1)) / (1.0 - gamma * gamma),
        (m(1) + gamma * m(0)) / (1.0 - gamma * gamma),
    ];
    assert!(
        max_abs_diff(&svi.solution.v, &v) < 1e-11,
        "{:?} vs {v:?}",
        svi.solution.v
    );
    for s in 0..2 {
        let w: Vec<f64> = (0..2)
            .map(|a| prior[2 * s + a] * (reward[2 * s + a] / alpha).exp())
            .collect();
        let total: f64 = w.iter().sum();
        for a in 0..2 {
            let got = svi.solution.policy[2 * s + a];
            assert!((got - w[a] / total).abs() < 1e-12, "π({a}|{s}) = {got}");
            let q = reward[2 * s + a] + gamma * v[1 - s];
            assert!((svi.solution.q[2 * s + a] - q).abs() < 1e-11);
        }
    }
    let one = Mdp::new(1, 3, 0.8, vec![0.2, -1.0, 0.7], vec![1.0; 3], vec![1.0]).unwrap();
    let p1 = [0.5, 0.25, 0.25];
    let svi = soft_value_iteration(&one, one.reward(), &p1, 0.3, 1e-14, 10_000).unwrap();
    let want = 0.3
        * [0.2_f64, -1.0, 0.7]
            .iter()
            .zip(&p1)
            .map(|(r, p)| p * (r / 0.3).exp())
            .sum::<f64>()
            .ln()
        / (1.0 - 0.8);
    assert!(
        (svi.solution.v[0] - want).abs() < 1e-11,
        "{} vs {want}",
        svi.solution.v[0]
    );
}

/// On the grid worlds soft value iteration reaches the soft Bellman fixed point (residual
/// < 1e-10), its value is `E_π[Q] − α KL(π ‖ p)`, and the notebook's soft policy iteration
/// finds the same policy, its Q table shifted by one constant (the notebook's
/// `(1 − γ) Σ μ v` term; the spread allows for its `log(EPS + π)`).
#[test]
fn soft_bellman_fixed_point_and_the_notebooks_iteration() {
    for task in Task::ALL {
        let mdp = task.mdp(Wind::Nominal).unwrap();
        let prior = soft::uniform_policy(mdp.n_states(), mdp.n_actions());
        for alpha in [0.1, 1e-3] {
            let svi =
                soft_value_iteration(&mdp, mdp.reward(), &prior, alpha, 1e-13, 100_000).unwrap();
            let residual =
                soft_bellman_residual(&mdp, mdp.reward(), &prior, alpha, &svi.solution.q);
            assert!(
                residual < 1e-10,
                "{task:?} α {alpha}: residual {residual:e}"
            );
            assert_eq!(residual, svi.residual);
            for s in 0..mdp.n_states() {
                let row = s * 4..(s + 1) * 4;
                let pi = &svi.solution.policy[row.clone()];
                let q = &svi.solution.q[row];
                let eq: f64 = pi.iter().zip(q).map(|(p, q)| p * q).sum();
                let kl: f64 = pi
                    .iter()
                    .filter(|p| **p > 0.0)
                    .map(|p| p * (p / 0.25).ln())
                    .sum();
                let v = svi.solution.v[s];
                assert!(
                    (v - (eq - alpha * kl)).abs() < 1e-9 * v.abs().max(1.0),
                    "{task:?} s {s}"
                );
            }
            let nb = SoftPolicyIteration::new(&prior, alpha)
                .run(&mdp, mdp.reward())
                .unwrap();
            let dp = max_abs_diff(&nb.policy, &svi.solution.policy);
            assert!(dp < 1e-5, "{task:?} α {alpha}: policies differ by {dp:e}");
            let shift: Vec<f64> =
                nb.q.iter()
                    .zip(&svi.solution.q)
                    .map(|(a, b)| a - b)
                    .collect();
            let lo = shift.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = shift.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(
                hi - lo < 1e-5,
                "{task:?} α {alpha}: shift spread {}",
                hi - lo
            );
        }
    }
}

/// BC by counts on a hand-made table, and the sparse task's demonstrations: the greedy expert
/// walks the same 11 steps to the goal in each of the 100 episodes (deterministic dynamics, one
/// start state), so 12 pairs are counted 100 times each, whatever the draws.
#[test]
fn behaviour_cloning_counts() {
    let counts = [2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    let prior = [0.25; 8];
    let pi = bc::behaviour_cloning(&counts, &prior, 4).unwrap();
    let z = 2.0_f64.exp() + 2.0 + 1.0_f64.exp();
    let want = [2.0_f64.exp() / z, 1.0 / z, 1.0 / z, 1.0_f64.exp() / z];
    for a in 0..4 {
        assert!((pi[a] - want[a] - 1e-6).abs() < 1e-15, "a {a}: {}", pi[a]);
        assert!((pi[4 + a] - 0.25 - 1e-6).abs() < 1e-15);
    }
    let mdp = Task::Sparse.mdp(Wind::Nominal).unwrap();
    let teacher = expert::soft_expert(&mdp).unwrap();
    for rng in [DemoRng::Threefry, DemoRng::ChaCha8] {
        let demos = simulate(
            &mdp,
            &teacher.policy,
            &Task::Sparse.absorbing(),
            100,
            rng,
            3,
        )
        .unwrap();
        assert_eq!((demos.episodes, demos.steps.len()), (100, 1200));
        let visited: Vec<f64> = demos.counts.iter().copied().filter(|c| *c > 0.0).collect();
        assert_eq!(visited, vec![100.0; 12]);
        assert_eq!(demos.steps[0], (0, demos.steps[0].1));
        assert_eq!(demos.steps[11].0, 90);
    }
}

/// The demonstrations of the dense task are the notebook's, pair for pair (JAX's Threefry
/// stream from PRNGKey(0)); ChaCha8 draws other episodes.
#[test]
fn dense_demonstrations_are_the_notebooks() {
    let mdp = Task::Dense.mdp(Wind::Nominal).unwrap();
    let teacher = expert::soft_expert(&mdp).unwrap();
    let demos = simulate(
        &mdp,
        &teacher.policy,
        &Task::Dense.absorbing(),
        100,
        DemoRng::Threefry,
        0,
    )
    .unwrap();
    let pairs: Vec<(usize, usize, usize)> = demos
        .counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0.0)
        .map(|(i, c)| (i / 4, i % 4, *c as usize))
        .collect();
    assert_eq!(pairs, DENSE_VISITED_PAIRS);
    let other = simulate(
        &mdp,
        &teacher.policy,
        &Task::Dense.absorbing(),
        100,
        DemoRng::ChaCha8,
        0,
    )
    .unwrap();
    assert_ne!(other.counts, demos.counts);
}

/// `(state, action, count)` of the notebook's dense demonstrations (`experience.sum(0)`, its
/// non-zero entries), printed by tools/csil_tabular_reference.py (JAX 0.10.2).
const DENSE_VISITED_PAIRS: &[(usize, usize, usize)] = &[
    (1, 2, 1),
    (4, 2, 1),
    (5, 2, 2),
    (6, 2, 2),
    (7, 2, 1),
    (8, 2, 1),
    (10, 2, 1),
    (11, 2, 3),
    (12, 2, 2),
    (14, 2, 2),
    (15, 2, 4),
    (16, 2, 3),
    (17, 2, 4),
    (18, 2, 2),
    (19, 2, 2),
    (20, 0, 1),
    (21, 2, 4),
    (22, 2, 2),
    (23, 2, 6),
    (24, 1, 4),
    (25, 0, 4),
    (26, 2, 8),
    (27, 2, 5),
    (28, 2, 4),
    (29, 1, 2),
    (30, 0, 2),
    (31, 0, 6),
    (32, 0, 21),
    (33, 1, 8),
    (34, 1, 2),
    (35, 0, 2),
    (36, 0, 11),
    (37, 0, 27),
    (38, 1, 8),
    (39, 1, 2),
    (40, 0, 2),
    (41, 0, 2),
    (42, 3, 5),
    (43, 1, 3),
    (44, 1, 1),
    (47, 3, 1),
    (50, 0, 2),
    (51, 0, 3),
    (52, 2, 6),
    (53, 1, 2),
    (55, 0, 2),
    (56, 0, 4),
    (57, 2, 5),
    (58, 1, 1),
    (60, 0, 1),
    (61, 0, 3),
    (62, 2, 11),
    (66, 0, 1),
    (67, 2, 10),
    (68, 1, 2),
    (69, 1, 1),
    (70, 0, 1),
    (71, 0, 6),
    (72, 0, 27),
    (73, 1, 8),
    (74, 1, 2),
    (75, 0, 1),
    (76, 0, 9),
    (77, 0, 25),
    (78, 1, 5),
    (80, 0, 3),
    (81, 3, 5),
    (82, 3, 2),
    (83, 3, 6),
    (84, 1, 3),
    (85, 0, 3),
    (86, 3, 4),
    (88, 3, 4),
    (89, 1, 2),
    (90, 3, 3),
    (91, 3, 2),
    (93, 3, 2),
    (94, 3, 3),
    (95, 3, 1),
    (96, 3, 1),
    (98, 3, 1),
];

fn fmt3(x: f64) -> String {
    format!("{x:.3}")
}

/// Expert, BC and CSIL are exact dynamic programming on the notebook's demonstrations: their
/// nominal columns equal the reference to three decimals.
#[test]
fn expert_bc_csil_equal_the_reference() {
    let t = table();
    let r = reference();
    for m in [Method::Expert, Method::Bc, Method::Csil] {
        for s in ["sparse-nominal", "dense-nominal"] {
            let got = t.table[m.name()][s];
            let want = r[m.name()][s];
            assert_eq!(
                fmt3(got),
                fmt3(want),
                "{} {s}: {got} vs reference {want}",
                m.name()
            );
        }
    }
}

/// The baselines follow the notebook's settings step for step, so IQ-Learn, PPIL and ME-IRL
/// equal the reference to three decimals too (the notes give no classifier-IRL row), and so does
/// GAIL on the sparse task.
///
/// GAIL on the dense task is within 5e-3 ([`GAIL_DENSE_TOLERANCE`]): its 100 adversarial rounds
/// amplify differences in the last bit. Its discriminator is `float32` (as the notebook's), and
/// XLA's `float32` exp and log are polynomial approximations that differ from the correctly
/// rounded libm values gprl gets in about 10% of the arguments by one ulp; the discriminator
/// losses agree to 1e-8 over the first rounds, drift apart by O(1) around rounds 38-46 and
/// settle again. The dense returns: 0.2554 / 0.1109 here, 0.2530 / 0.1083 in JAX, 0.2529 / 0.1079
/// with an `f64` discriminator; the tolerance is twice the largest spread.
#[test]
fn baselines_equal_the_reference() {
    let t = table();
    let r = reference();
    for m in [Method::IqLearn, Method::Ppil, Method::Gail, Method::MeIrl] {
        for s in ["sparse-nominal", "dense-nominal"] {
            let got = t.table[m.name()][s];
            let want = r[m.name()][s];
            if m == Method::Gail && s == "dense-nominal" {
                assert!(
                    (got - want).abs() < GAIL_DENSE_TOLERANCE,
                    "gail {s}: {got} vs {want}"
                );
            } else {
                assert_eq!(
                    fmt3(got),
                    fmt3(want),
                    "{} {s}: {got} vs reference {want}",
                    m.name()
                );
            }
        }
    }
}

/// How far GAIL's dense cells may be from the notebook's (see `baselines_equal_the_reference`).
const GAIL_DENSE_TOLERANCE: f64 = 5e-3;

/// GAIL with an `f64` discriminator lands in the same band: the spread is the method's
/// sensitivity to rounding, not a difference of algorithm.
#[test]
fn gail_with_an_f64_discriminator_is_in_the_same_band() {
    let mdp = Task::Dense.mdp(Wind::Nominal).unwrap();
    let prior = soft::uniform_policy(mdp.n_states(), mdp.n_actions());
    let teacher = expert::soft_expert(&mdp).unwrap();
    let demos = simulate(
        &mdp,
        &teacher.policy,
        &Task::Dense.absorbing(),
        100,
        DemoRng::Threefry,
        0,
    )
    .unwrap();
    let cfg = gail::GailConfig {
        float32_discriminator: false,
        ..gail::GailConfig::default()
    };
    let g = gail::gail(&mdp, &demos.counts, &prior, &cfg).unwrap();
    let jax = jax_rerun();
    for wind in Wind::ALL {
        let got =
            evaluate::notebook_return(&Task::Dense.mdp(wind).unwrap(), &g.solution.policy).unwrap();
        let want = jax["gail"][&Setting::new(Task::Dense, wind).name()];
        assert!(
            (got - want).abs() < GAIL_DENSE_TOLERANCE,
            "{wind:?}: {got} vs {want}"
        );
    }
}

/// Every cell, windy columns and classifier IRL included, against the notebook re-run with
/// JAX, to 1e-8: the computations are the same deterministic steps, and what differs is the
/// order of floating-point sums (XLA's reductions against sequential ones); every difference
/// measured is below 1e-9. GAIL's dense cells: within
/// [`GAIL_DENSE_TOLERANCE`]. The greedy expert's sparse-windy cell differs by a tie: in state 54
/// = (4, 5) moving left and moving up are worth the same (the grid is symmetric about the
/// anti-diagonal through the goal, but for the −20 state, whose e^{−200} weight is below f64
/// resolution); JAX's rounding keeps the two probabilities equal, so `greedy_pi` splits them,
/// gprl's differ by 2 ulp, so it takes one.
#[test]
fn every_cell_matches_the_jax_rerun() {
    let t = table();
    let jax = jax_rerun();
    for m in Method::ALL {
        for s in Setting::ALL {
            let (got, want) = (t.table[m.name()][&s.name()], jax[m.name()][&s.name()]);
            let tol = if m == Method::Gail && s.task == Task::Dense {
                GAIL_DENSE_TOLERANCE
            } else {
                1e-8
            };
            assert!(
                (got - want).abs() < tol,
                "{} {}: {got} vs JAX {want}",
                m.name(),
                s.name()
            );
        }
    }
    for s in Setting::ALL {
        let (got, want) = (t.greedy_expert[&s.name()], jax["greedy-expert"][&s.name()]);
        let tol = if s.name() == "sparse-windy" {
            1e-3
        } else {
            1e-8
        };
        assert!(
            (got - want).abs() < tol,
            "greedy expert {}: {got} vs JAX {want}",
            s.name()
        );
    }
}

/// The table's shape and the CSIL paper's claims on it: CSIL beats BC in every setting (it
/// carries the demonstrator's choices to unvisited states), and every policy does worse in the
/// wind than without it.
#[test]
fn the_table_ranks_as_the_paper_says() {
    let t = table();
    assert_eq!(t.table.len(), 8);
    for m in Method::ALL {
        let row = &t.table[m.name()];
        assert_eq!(row.len(), 4);
        for task in Task::ALL {
            let nominal = row[&Setting::new(task, Wind::Nominal).name()];
            let windy = row[&Setting::new(task, Wind::Windy).name()];
            assert!(windy < nominal, "{} {task:?}", m.name());
        }
    }
    for s in Setting::ALL {
        let (c, b) = (t.table["csil"][&s.name()], t.table["bc"][&s.name()]);
        assert!(c >= b, "{}: csil {c} < bc {b}", s.name());
    }
    for (m, row) in &t.difference {
        for (s, d) in row {
            assert_eq!(*d, t.table[m][s] - t.reference[m][s]);
        }
    }
}

/// The notebook's occupancy stops at a tolerance of 1e-4; the converged occupancy moves the
/// returns by less than 1e-3 (PPIL dense-nominal: 0.23898 against 0.23850).
#[test]
fn the_notebooks_tolerance_moves_returns_by_less_than_1e_3() {
    let t = table();
    for m in Method::ALL {
        for s in Setting::ALL {
            let (a, b) = (
                t.table[m.name()][&s.name()],
                t.converged[m.name()][&s.name()],
            );
            assert!(
                (a - b).abs() < 1e-3,
                "{} {}: {a} vs {b}",
                m.name(),
                s.name()
            );
        }
    }
}

/// With ChaCha8 draws the sparse task is unchanged: its demonstrations do not depend on the
/// draws (deterministic dynamics, one start state).
#[test]
fn chacha8_draws_change_only_the_dense_task() {
    let cfg = TabularConfig {
        demo_rng: DemoRng::ChaCha8,
        ..TabularConfig::default()
    };
    let sparse = run_task(Task::Sparse, &cfg).unwrap();
    let mdp = Task::Sparse.mdp(Wind::Windy).unwrap();
    for m in [Method::Bc, Method::Csil] {
        let got = evaluate::notebook_return(&mdp, &sparse.policies[&m]).unwrap();
        assert_eq!(got, table().table[m.name()]["sparse-windy"], "{}", m.name());
    }
}
