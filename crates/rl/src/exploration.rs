//! Exploration schedules and behaviour-policy choices.

/// Stable-Baselines3's `get_linear_fn(start, end, end_fraction)`: ε goes linearly from `start` to
/// `end` over the first `fraction` of training progress, then stays at `end`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearSchedule {
    /// Value at progress 0.
    pub start: f64,
    /// Value from progress `fraction` on.
    pub end: f64,
    /// Fraction of the total steps over which the value decays (> 0).
    pub fraction: f64,
}

impl LinearSchedule {
    /// Value at `progress` = steps done / total steps (SB3: `1 - progress_remaining`).
    pub fn value(&self, progress: f64) -> f64 {
        if progress > self.fraction || self.fraction <= 0.0 {
            self.end
        } else {
            self.start + progress * (self.end - self.start) / self.fraction
        }
    }
    /// Value after `step` of `total` steps.
    pub fn at_step(&self, step: u64, total: u64) -> f64 {
        self.value(step as f64 / total.max(1) as f64)
    }
}

/// Behaviour policy of a GP value agent (thesis section 3.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Exploration {
    /// argmax over actions of one draw from the joint posterior of q(s, a) over all a (default).
    #[default]
    Thompson,
    /// argmax of mean + β · sd (thesis: β = 1.5).
    Ucb {
        /// Exploration weight β >= 0.
        beta: f64,
    },
    /// ε-greedy on the posterior mean; ε decays linearly from `start` to `end` over `steps`.
    EpsilonGreedy {
        /// Initial ε (thesis: 1.0).
        start: f64,
        /// Final ε (thesis: 0.1).
        end: f64,
        /// Steps of linear decay (thesis, Lunar Lander: 100 000).
        steps: u64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sb3_linear_schedule() {
        let s = LinearSchedule {
            start: 1.0,
            end: 0.04,
            fraction: 0.16,
        };
        assert_eq!(s.value(0.0), 1.0);
        assert!((s.value(0.08) - 0.52).abs() < 1e-12);
        assert!((s.value(0.16) - 0.04).abs() < 1e-12);
        assert_eq!(s.value(0.5), 0.04);
        assert!((s.at_step(4000, 50_000) - (1.0 - 0.08 / 0.16 * 0.96)).abs() < 1e-12);
    }
}
