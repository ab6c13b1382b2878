//! Render one heuristic-policy episode of every registered env to `OUTDIR/<name>.gif`.
//!
//! `cargo run --release -p gprl-envs --example render_all -- OUTDIR` (default `envs-gifs`).

fn main() -> Result<(), gprl_envs::EnvError> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "envs-gifs".into());
    std::fs::create_dir_all(&dir).map_err(|e| gprl_envs::EnvError::Io {
        path: dir.clone(),
        message: e.to_string(),
    })?;
    for name in gprl_envs::registry::names() {
        let cfg = gprl_envs::RenderConfig {
            env: name.to_string(),
            policy: gprl_envs::PolicyKind::Heuristic,
            seed: 0,
            out: format!("{dir}/{name}.gif").into(),
            frame_skip: 2,
            ..Default::default()
        };
        let r = gprl_envs::render_episode(&cfg)?;
        println!(
            "{name}: {} frames, return {:.2}, length {}, {:?}",
            r.frames, r.episode_return, r.length, r.end
        );
    }
    Ok(())
}
