//! Explanation (paper section IV, the EEC framework): how individual decisions add up to collective
//! behaviour. Ghost probes ([`probe`]) observe frozen snapshots through the environment's one observation
//! function; the Agent Response Map and its spatial gradient ([`arm`]); the predators' Voronoi diagram and
//! the prey's distance to its boundary ([`voronoi`]).

pub mod ablation;
pub mod arm;
pub mod probe;
pub mod report;
pub mod shap;
pub mod voronoi;
