//! The cluster-bounds kit of the cut methods (Walter et al. 2005, 2006): the cut heap,
//! the bounds of a light cluster at a gather point, the render's light trees as a cut sees
//! them, and the spot lights' direct-light cut. Shared by Lightcuts, MDLC and the spot
//! stage of every method.

pub mod bounds;
pub mod heap;
pub mod spot;
mod trees;

pub(crate) use trees::{frame_trees, magnitude, Target, Trees};
