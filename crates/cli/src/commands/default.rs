//! `gprl` with no arguments: a short, useful default run, then what to try next.

use anyhow::Result;

use crate::output::Out;

/// Run the default job.
pub fn run(out: Out) -> Result<()> {
    let summary = gprl_envs::rollout(&gprl_envs::RolloutConfig {
        env: "LunarLander-v3".into(),
        policy: gprl_envs::PolicyKind::Heuristic,
        episodes: 5,
        ..Default::default()
    })?
    .1;
    out.say(format!(
        "LunarLander-v3, heuristic controller, 5 episodes: mean return {:.1}",
        summary.mean_return
    ));
    out.say("next: gprl env list | gprl env render --env LunarLander-v3 --policy heuristic --out lander.gif");
    out.summary(&summary)
}
