//! `forward_env!`: the `Env` methods a wrapper leaves alone, forwarded to its inner env.

/// Inside an `impl Env for Wrapper`, `forward_env!(inner: method, ...)` defines each listed
/// method as a call to `self.inner.method(...)`. Wrappers write out only what they change.
macro_rules! forward_env {
    ($inner:ident: $($method:ident),* $(,)?) => {
        $( forward_env!(@one $inner $method); )*
    };
    (@one $i:ident observation_space) => {
        fn observation_space(&self) -> $crate::core::Space { self.$i.observation_space() }
    };
    (@one $i:ident action_space) => {
        fn action_space(&self) -> $crate::core::Space { self.$i.action_space() }
    };
    (@one $i:ident state) => {
        fn state(&self) -> Vec<f64> { self.$i.state() }
    };
    (@one $i:ident set_state) => {
        fn set_state(&mut self, state: &[f64]) -> $crate::error::Result<()> { self.$i.set_state(state) }
    };
    (@one $i:ident observe) => {
        fn observe(&self) -> $crate::core::Obs { self.$i.observe() }
    };
    (@one $i:ident render) => {
        fn render(&self) -> $crate::core::Frame { self.$i.render() }
    };
    (@one $i:ident dt) => {
        fn dt(&self) -> f64 { self.$i.dt() }
    };
    (@one $i:ident render_fps) => {
        fn render_fps(&self) -> f64 { self.$i.render_fps() }
    };
    (@one $i:ident rng_state) => {
        fn rng_state(&self) -> Option<$crate::np_random::RngState> { self.$i.rng_state() }
        fn set_rng_state(&mut self, s: &$crate::np_random::RngState) -> $crate::error::Result<()> {
            self.$i.set_rng_state(s)
        }
    };
    (@one $i:ident max_episode_steps) => {
        fn max_episode_steps(&self) -> Option<usize> { self.$i.max_episode_steps() }
    };
}
