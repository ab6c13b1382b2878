//! One member (a TS∞ posterior sample) or the mean of the members' means, as batched
//! [`StateModel`]s.

use std::cell::RefCell;
use std::sync::Arc;

use gprl_control::dynamics::StateModel;
use gprl_control::ControlError;
use gprl_nn::Cache;

use super::predict::member_forward;
use super::state::EnsembleFit;
use crate::gp_dynamics::check_state_model_args;

/// `s' = s + Δ` with `Δ` member `member`'s mean, or (`None`) the mean over members.
pub(super) struct MemberModel {
    fit: Arc<EnsembleFit>,
    member: Option<usize>,
}

/// Per-thread buffers of a batched forward: inputs `[K, D]`, one member's means and their sum
/// (`[K, d_s]` each), and the network cache.
#[derive(Default)]
struct Scratch {
    x: Vec<f64>,
    mu: Vec<f64>,
    acc: Vec<f64>,
    cache: Cache<f64>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl MemberModel {
    pub(super) fn new(fit: &Arc<EnsembleFit>, member: Option<usize>) -> Self {
        Self {
            fit: Arc::clone(fit),
            member,
        }
    }
}

impl StateModel for MemberModel {
    fn state_dim(&self) -> usize {
        self.fit.encoding.state_dim
    }

    fn action_dim(&self) -> usize {
        self.fit.encoding.action_dim
    }

    fn predict(
        &self,
        states: &[f64],
        actions: &[f64],
        next: &mut [f64],
        _rewards: &mut [f64],
    ) -> gprl_control::Result<()> {
        let f = &*self.fit;
        let enc = &f.encoding;
        let (ds, da, d) = (enc.state_dim, enc.action_dim, enc.input_dim());
        let k = check_state_model_args(ds, da, states, actions, next)?;
        let members: &[super::state::Member] = match self.member {
            Some(e) => std::slice::from_ref(&f.members[e]),
            None => &f.members,
        };
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            s.x.resize(k * d, 0.0);
            s.mu.resize(k * ds, 0.0);
            s.acc.clear();
            s.acc.resize(k * ds, 0.0);
            for c in 0..k {
                let x = &mut s.x[c * d..(c + 1) * d];
                enc.encode(
                    &states[c * ds..(c + 1) * ds],
                    &actions[c * da..(c + 1) * da],
                    x,
                );
                f.x_scale.apply(x);
            }
            for m in members {
                member_forward(m, &s.x, k, &mut s.cache, &mut s.mu, None).map_err(|e| {
                    ControlError::InvalidConfig {
                        field: "ensemble member forward",
                        value: e.to_string(),
                        reason: "network evaluation failed",
                    }
                })?;
                for (a, m) in s.acc.iter_mut().zip(&s.mu) {
                    *a += m;
                }
            }
            let w = 1.0 / members.len() as f64;
            for (i, (n, a)) in next.iter_mut().zip(&s.acc).enumerate() {
                let o = i % ds;
                *n = states[i] + f.y_scale.mean[o] + f.y_scale.std[o] * w * a;
            }
            Ok(())
        })
    }
}
