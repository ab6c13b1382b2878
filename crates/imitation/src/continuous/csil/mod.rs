//! Continuous coherent soft imitation learning (Watson, Huang & Heess 2023, Algorithm 2;
//! reference google-deepmind/csil): the coherent reward and its refinement ([`reward`]), the
//! critic's SARSA pretraining with the action-gradient penalty ([`pretrain`]) and the online soft
//! RL step on demonstration + online minibatches ([`update`]). BC is [`super::bc`].

pub mod pretrain;
pub mod reward;
pub mod update;
