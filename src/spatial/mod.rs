//! Spatial queries: the one place that finds who is near whom.
//!
//! Everything that asks for neighbours goes through this module, with minimum images on the torus:
//! - [`View::nearest`]: the `k` nearest agents of one query point within a radius, by increasing distance
//!   (ties by index). Every observation reads the world through it, so real robots and the explanation
//!   module's ghost probes see the same thing.
//! - [`Neighbours`]: every agent's neighbours within a radius at once, from a cell grid (`O(N)` at fixed
//!   density), sorted by index; what the rule-based baselines and the safety shield's pair loop use.
//! - [`BucketGrid`]: fixed points (a shape's cell centres) in square buckets, for the nearest cell and the
//!   cells under a disc.
//!
//! It sits above `world` (for [`Arena`](crate::world::Arena)'s metric) and below `task`, the action
//! filters and the baselines.

mod buckets;
mod neighbours;
mod view;

pub use buckets::{bounds, BucketGrid};
pub use neighbours::{Nb, Neighbours};
pub use view::{Neighbour, Observer, View};
