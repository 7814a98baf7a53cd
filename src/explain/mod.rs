//! Explanation (paper section IV, the EEC framework): how individual decisions add up to collective
//! behaviour. Ghost probes ([`probe`]) observe frozen snapshots through the environment's one observation
//! function; the Agent Response Map and its spatial gradient ([`arm`]); the predators' Voronoi diagram and
//! the prey's distance to its boundary ([`voronoi`]); a critic map against the target shape
//! ([`shape_stats`]); SHAP attributions ([`shap`]); and the figures made of them ([`figure`]).

pub mod arm;
pub mod figure;
pub mod probe;
pub mod shap;
pub mod shape_stats;
pub mod voronoi;
