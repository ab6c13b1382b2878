//! One SAC gradient step, in Stable-Baselines3's order (`SAC.train`), read top to bottom:
//!
//! 1. draw `ã, log π(ã|s)` from the current actor (gSDE: after a fresh noise matrix);
//! 2. learned α: `α = e^{log α}` *before* its step, then one Adam step on the temperature loss;
//! 3. without gradients: `a' ~ π(·|s')`, the target critics' minimum, the soft target `y`;
//! 4. the critic loss on the stored actions, one Adam step of every critic;
//! 5. the actor loss with the **updated** critics at `ã`, one Adam step of the actor;
//! 6. Polyak-average the target critics every `target_update_interval` gradient steps of the
//!    call.
//!
//! Every loss term goes through [`super::losses`], and the [`super::losses::SoftTerms`] of the
//! agent can add to each of them.

use super::agent::Sac;
use super::critic::{critic_input, forward_all, min_q};
use super::losses::{actor_loss, critic_loss, entropy_coef_loss, soft_target};
use super::nn_err;
use super::step::{StepNoise, StepStats};
use crate::buffer::ContinuousBatch;
use crate::error::{Result, RlError};
use gprl_nn::Cache;
use rand::Rng;
use rand_distr::StandardNormal;

impl Sac {
    /// Draw the noise of one gradient step on `batch` rows from the training stream.
    pub(super) fn draw_step_noise(&mut self, batch: usize) -> StepNoise {
        let d = self.actor.act_dim();
        let rng = &mut self.train_rng;
        let mut normals = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| rng.sample::<f32, _>(StandardNormal))
                .collect()
        };
        if self.actor.is_sde() {
            StepNoise::Sde {
                matrix: normals(self.actor.latent_dim() * d),
            }
        } else {
            StepNoise::Gaussian {
                obs: normals(batch * d),
                next_obs: normals(batch * d),
            }
        }
    }

    /// `gradient_steps` SB3 gradient steps on minibatches sampled uniformly with replacement
    /// (the learning rates set from the schedule first); returns each step's statistics.
    pub fn train(&mut self, gradient_steps: usize) -> Result<Vec<StepStats>> {
        let progress = 1.0 - self.num_timesteps as f64 / self.cfg.total_timesteps as f64;
        self.set_learning_rate(self.cfg.learning_rate.value(progress) as f32);
        let mut stats = Vec::with_capacity(gradient_steps);
        for g in 0..gradient_steps {
            let idx = self
                .buffer
                .sample_indices(self.cfg.batch_size, &mut self.train_rng);
            let mut batch = std::mem::take(&mut self.ws.batch);
            self.buffer.gather(&idx, &mut batch);
            let r = self.terms.prepare_batch(&mut batch).and_then(|_| {
                let noise = self.draw_step_noise(batch.len());
                self.train_step(&batch, &noise, g)
            });
            self.ws.batch = batch;
            stats.push(r?);
        }
        Ok(stats)
    }

    /// One gradient step on a given minibatch with given noise; `gradient_step` is the step's
    /// index within its training call (the Polyak update runs when it is a multiple of
    /// `target_update_interval`). The batch is used as given ([`super::losses::SoftTerms::
    /// prepare_batch`] is [`train`](Self::train)'s).
    pub fn train_step(
        &mut self,
        batch: &ContinuousBatch,
        noise: &StepNoise,
        gradient_step: usize,
    ) -> Result<StepStats> {
        self.check_batch(batch, noise)?;
        let (noise_obs, noise_next) = split(noise);
        // 1. ã, log π(ã|s) from the current actor.
        self.actor
            .sample(&batch.obs, batch.len(), noise_obs, &mut self.ws.pass)?;
        // 2. The temperature: α before its step, then the step.
        let (alpha, ent_coef_loss) = match self.alpha_adam.as_mut() {
            Some(adam) => {
                let alpha = self.log_alpha.exp();
                let (loss, g) =
                    entropy_coef_loss(self.log_alpha, self.ws.pass.log_prob(), self.target_entropy);
                let mut p = [self.log_alpha];
                adam.step(&mut p, &[g]).map_err(nn_err)?;
                self.log_alpha = p[0];
                (alpha, Some(loss))
            }
            None => (self.fixed_alpha, None),
        };
        // 3. The soft target, without gradients.
        self.soft_targets(batch, noise_next, alpha)?;
        // 4. The critics on the stored actions.
        let critic_loss = self.critic_loss_grads(batch)?;
        for (i, adam) in self.critic_adams.iter_mut().enumerate() {
            adam.step(&mut self.critics.nets[i].params, &self.ws.grads[i])
                .map_err(nn_err)?;
        }
        // 5. The actor against the updated critics.
        let actor_loss = self.actor_loss_grads(batch, alpha)?;
        let (g, a) = (&self.ws.actor_grads, &mut self.actor_adam);
        a.trunk
            .step(&mut self.actor.trunk.params, &g.trunk)
            .and_then(|_| a.head.step(&mut self.actor.head.params, &g.head))
            .and_then(|_| a.log_std.step(&mut self.actor.log_std, &g.log_std))
            .map_err(nn_err)?;
        // 6. Targets.
        if gradient_step as u64 % self.cfg.target_update_interval == 0 {
            self.critics.polyak(self.cfg.tau as f32)?;
        }
        self.n_updates += 1;
        let stats = StepStats {
            critic_loss,
            actor_loss,
            ent_coef: alpha,
            ent_coef_loss,
        };
        if !(stats.critic_loss.is_finite() && stats.actor_loss.is_finite()) {
            return Err(RlError::NonFinite {
                what: format!("sac losses {stats:?}"),
            });
        }
        Ok(stats)
    }

    fn check_batch(&self, batch: &ContinuousBatch, noise: &StepNoise) -> Result<()> {
        let (od, ad) = (self.actor.obs_dim(), self.actor.act_dim());
        let b = batch.len();
        let shape = |what, expected, got| {
            if expected == got {
                Ok(())
            } else {
                Err(RlError::ShapeMismatch {
                    what,
                    expected,
                    got,
                })
            }
        };
        if b == 0 {
            return Err(RlError::ShapeMismatch {
                what: "sac batch rows",
                expected: 1,
                got: 0,
            });
        }
        shape("sac batch obs", b * od, batch.obs.len())?;
        shape("sac batch next_obs", b * od, batch.next_obs.len())?;
        shape("sac batch actions", b * ad, batch.actions.len())?;
        shape("sac batch dones", b, batch.dones.len())?;
        match noise {
            StepNoise::Gaussian { obs, next_obs } if !self.actor.is_sde() => {
                shape("sac noise", b * ad, obs.len())?;
                shape("sac noise", b * ad, next_obs.len())
            }
            StepNoise::Sde { matrix } if self.actor.is_sde() => {
                shape("sac gSDE noise", self.actor.log_std.len(), matrix.len())
            }
            _ => Err(RlError::ShapeMismatch {
                what: "sac noise kind (gSDE or not)",
                expected: self.actor.is_sde() as usize,
                got: (!self.actor.is_sde()) as usize,
            }),
        }
    }

    fn ensure_workspace(&mut self) {
        let nc = self.critics.len();
        let np = self.critics.nets[0].num_params();
        let ws = &mut self.ws;
        ws.caches.resize_with(nc, Cache::default);
        ws.q.resize_with(nc, Vec::new);
        ws.dq.resize_with(nc, Vec::new);
        ws.grads.resize_with(nc, || vec![0.0; np]);
        if ws.actor_grads.trunk.len() != self.actor.trunk.num_params() {
            ws.actor_grads = self.actor.zero_grads();
        }
    }

    /// Step 3: `a' ~ π(·|s')` with `noise`, the target critics' minimum at `(s', a')` and the
    /// soft target `y` (into the workspace).
    fn soft_targets(&mut self, batch: &ContinuousBatch, noise: &[f32], alpha: f32) -> Result<()> {
        self.ensure_workspace();
        let (od, ad, b) = (self.actor.obs_dim(), self.actor.act_dim(), batch.len());
        let ws = &mut self.ws;
        self.actor
            .sample(&batch.next_obs, b, noise, &mut ws.next_pass)?;
        critic_input(&batch.next_obs, ws.next_pass.actions(), od, ad, &mut ws.x);
        forward_all(&self.critics.targets, &ws.x, b, &mut ws.caches, &mut ws.q)?;
        min_q(&ws.q, &mut ws.min, &mut ws.arg);
        let has_prior =
            self.terms
                .log_prior(&batch.next_obs, ws.next_pass.actions(), &mut ws.prior, None)?;
        soft_target(
            &batch.rewards,
            &batch.dones,
            self.cfg.gamma as f32,
            &ws.min,
            ws.next_pass.log_prob(),
            has_prior.then_some(ws.prior.as_slice()),
            alpha,
            self.terms.as_ref(),
            &mut ws.y,
        );
        Ok(())
    }

    /// Step 4 without the optimiser: the critic loss at the stored actions against the
    /// workspace's targets, its parameter gradients (plus any extra terms') into the workspace.
    fn critic_loss_grads(&mut self, batch: &ContinuousBatch) -> Result<f32> {
        self.ensure_workspace();
        let (od, ad, b) = (self.actor.obs_dim(), self.actor.act_dim(), batch.len());
        let ws = &mut self.ws;
        critic_input(&batch.obs, &batch.actions, od, ad, &mut ws.x);
        forward_all(&self.critics.nets, &ws.x, b, &mut ws.caches, &mut ws.q)?;
        let loss = critic_loss(&ws.q, &ws.y, &mut ws.dq);
        for (i, net) in self.critics.nets.iter().enumerate() {
            net.backward(&mut ws.caches[i], &ws.dq[i], &mut ws.grads[i])
                .map_err(nn_err)?;
        }
        Ok(loss
            + self
                .terms
                .critic_extra(&self.critics.nets, batch, &mut ws.grads)?)
    }

    /// Step 5 without the optimiser: the actor loss of the workspace's draw at `s` against the
    /// current critics, its parameter gradients into the workspace.
    fn actor_loss_grads(&mut self, batch: &ContinuousBatch, alpha: f32) -> Result<f32> {
        self.ensure_workspace();
        let (od, ad, b) = (self.actor.obs_dim(), self.actor.act_dim(), batch.len());
        let ws = &mut self.ws;
        critic_input(&batch.obs, ws.pass.actions(), od, ad, &mut ws.x);
        forward_all(&self.critics.nets, &ws.x, b, &mut ws.caches, &mut ws.q)?;
        min_q(&ws.q, &mut ws.min, &mut ws.arg);
        let has_prior = self.terms.log_prior(
            &batch.obs,
            ws.pass.actions(),
            &mut ws.prior,
            Some(&mut ws.prior_grad),
        )?;
        let loss = actor_loss(
            alpha,
            ws.pass.log_prob(),
            has_prior.then_some(ws.prior.as_slice()),
            &ws.min,
            &mut ws.d_logp,
            &mut ws.d_minq,
        );
        // ∂L/∂ã through the critic that attains the minimum in each row: each critic's input
        // gradient on its own rows only (the others' are zero), half the work of both on all.
        ws.d_action.clear();
        ws.d_action.resize(b * ad, 0.0);
        let w = od + ad;
        for (i, net) in self.critics.nets.iter().enumerate() {
            ws.rows.clear();
            ws.rows.extend((0..b).filter(|&r| ws.arg[r] == i));
            if ws.rows.is_empty() {
                continue;
            }
            ws.caches[i]
                .select_rows(&ws.rows, &mut ws.sub)
                .map_err(nn_err)?;
            ws.gout.clear();
            ws.gout.extend(ws.rows.iter().map(|&r| ws.d_minq[r]));
            ws.gin.resize(ws.rows.len() * w, 0.0);
            net.input_gradient(&mut ws.sub, &ws.gout, &mut ws.gin)
                .map_err(nn_err)?;
            for (&r, row) in ws.rows.iter().zip(ws.gin.chunks_exact(w)) {
                ws.d_action[r * ad..(r + 1) * ad].copy_from_slice(&row[od..]);
            }
        }
        if has_prior {
            // ∂/∂ã of −α/B · log p(ã|s)
            let c = alpha / b as f32;
            for (x, g) in ws.d_action.iter_mut().zip(&ws.prior_grad) {
                *x -= c * *g;
            }
        }
        self.actor
            .backward(&mut ws.pass, &ws.d_action, &ws.d_logp, &mut ws.actor_grads)?;
        Ok(loss)
    }
}

fn split(noise: &StepNoise) -> (&[f32], &[f32]) {
    match noise {
        StepNoise::Gaussian { obs, next_obs } => (obs, next_obs),
        StepNoise::Sde { matrix } => (matrix, matrix),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sac::config::{EntCoef, SacConfig};
    use gprl_envs::Space;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn agent(sde: bool, d: usize) -> Sac {
        let cfg = SacConfig {
            net_arch: vec![8, 6],
            use_sde: sde,
            log_std_init: -0.5,
            ent_coef: EntCoef::Fixed(0.3),
            ..SacConfig::default()
        };
        let space = Space::Box {
            low: vec![-2.0; d],
            high: vec![2.0; d],
        };
        Sac::new(cfg, 3, &space, 5).unwrap()
    }

    fn batch(rng: &mut ChaCha8Rng, b: usize, d: usize) -> ContinuousBatch {
        let mut u = |n: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..n).map(|_| rng.random_range(lo..hi)).collect()
        };
        ContinuousBatch {
            obs: u(b * 3, -1.0, 1.0),
            next_obs: u(b * 3, -1.0, 1.0),
            actions: u(b * d, -0.9, 0.9),
            rewards: u(b, -2.0, 0.0),
            dones: (0..b).map(|i| (i % 5 == 0) as u8 as f32).collect(),
        }
    }

    fn norm(v: &[f32]) -> f64 {
        v.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt()
    }

    /// Central difference of `f` along the unit direction of `g` against `|g|` (f32, so a
    /// relative tolerance of 2 %; a wrong term in a gradient is off by far more).
    fn check_direction(g: &[f32], f: &mut dyn FnMut(f32) -> f32, what: &str) {
        let n = norm(g);
        assert!(n > 1e-4, "{what}: gradient norm {n}");
        let h = 2e-3f32;
        let fd = (f(h) as f64 - f(-h) as f64) / (2.0 * h as f64);
        assert!((fd - n).abs() / n < 2e-2, "{what}: fd {fd} vs |g| {n}");
    }

    /// The critic and actor losses' parameter gradients, through the networks and both policy
    /// heads, against central differences.
    #[test]
    fn critic_and_actor_gradients_match_finite_differences() {
        for (sde, d) in [(false, 1), (false, 2), (true, 2)] {
            let mut rng = ChaCha8Rng::seed_from_u64(d as u64 + sde as u64);
            let mut a = agent(sde, d);
            // Move the targets off the online critics.
            for t in &mut a.critics.targets {
                t.params
                    .iter_mut()
                    .for_each(|p| *p += rng.random_range(-0.05..0.05));
            }
            let bt = batch(&mut rng, 16, d);
            let noise = a.draw_step_noise(16);
            let (n_obs, n_next) = split(&noise);
            let (n_obs, n_next) = (n_obs.to_vec(), n_next.to_vec());
            a.soft_targets(&bt, &n_next, 0.3).unwrap();
            a.critic_loss_grads(&bt).unwrap();
            for i in 0..a.critics.len() {
                let g = a.ws.grads[i].clone();
                let n = norm(&g) as f32;
                let base = a.critics.nets[i].params.clone();
                check_direction(
                    &g,
                    &mut |h| {
                        for ((p, b), gg) in a.critics.nets[i].params.iter_mut().zip(&base).zip(&g) {
                            *p = *b + h * *gg / n;
                        }
                        let l = a.critic_loss_grads(&bt).unwrap();
                        a.critics.nets[i].params.copy_from_slice(&base);
                        l
                    },
                    &format!("critic {i} (sde {sde}, d {d})"),
                );
            }
            a.actor.sample(&bt.obs, 16, &n_obs, &mut a.ws.pass).unwrap();
            a.actor_loss_grads(&bt, 0.3).unwrap();
            let g = a.ws.actor_grads.clone();
            let flat: Vec<f32> = g
                .trunk
                .iter()
                .chain(&g.head)
                .chain(&g.log_std)
                .copied()
                .collect();
            let n = norm(&flat) as f32;
            let base = a.actor.clone();
            check_direction(
                &flat,
                &mut |h| {
                    let mut act = base.clone();
                    for (p, gg) in act.trunk.params.iter_mut().zip(&g.trunk) {
                        *p += h * *gg / n;
                    }
                    for (p, gg) in act.head.params.iter_mut().zip(&g.head) {
                        *p += h * *gg / n;
                    }
                    for (p, gg) in act.log_std.iter_mut().zip(&g.log_std) {
                        *p += h * *gg / n;
                    }
                    a.actor = act;
                    a.actor.sample(&bt.obs, 16, &n_obs, &mut a.ws.pass).unwrap();
                    let l = a.actor_loss_grads(&bt, 0.3).unwrap();
                    a.actor = base.clone();
                    l
                },
                &format!("actor (sde {sde}, d {d})"),
            );
            if sde {
                // The log-std matrix on its own (its share of the whole gradient is small).
                let n = norm(&g.log_std) as f32;
                check_direction(
                    &g.log_std,
                    &mut |h| {
                        let mut act = base.clone();
                        for (p, gg) in act.log_std.iter_mut().zip(&g.log_std) {
                            *p += h * *gg / n;
                        }
                        a.actor = act;
                        a.actor.sample(&bt.obs, 16, &n_obs, &mut a.ws.pass).unwrap();
                        let l = a.actor_loss_grads(&bt, 0.3).unwrap();
                        a.actor = base.clone();
                        l
                    },
                    "gSDE log-std matrix",
                );
            }
        }
    }

    #[test]
    fn a_batch_or_noise_of_the_wrong_shape_is_an_error() {
        let mut a = agent(false, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut bt = batch(&mut rng, 4, 1);
        let noise = a.draw_step_noise(4);
        bt.actions.pop();
        assert!(a.train_step(&bt, &noise, 0).is_err());
        let bt = batch(&mut rng, 4, 1);
        let sde_noise = StepNoise::Sde {
            matrix: vec![0.0; 6],
        };
        assert!(a.train_step(&bt, &sde_noise, 0).is_err());
        assert!(a.train_step(&bt, &noise, 0).is_ok());
    }
}
