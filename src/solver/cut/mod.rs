//! The cluster-bounds kit of the cut methods (Walter et al. 2005, 2006): the cut heap,
//! the bounds of a light cluster at a gather point, the render's light trees as a cut sees
//! them, and the spot lights' direct-light cut. Shared by Lightcuts, MDLC and the spot
//! stage of every method.

pub mod bounds;
pub mod heap;
pub mod spot;
mod trees;

pub(crate) use trees::{frame_trees, magnitude, Target, Trees};

use super::Flags;

/// The flags of the cut methods (Lightcuts and MDLC).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Lightcuts and Multidimensional Lightcuts")]
pub struct CutArgs {
    /// Relative error threshold of a cut [default: 0.004] (paper: 0.02, from Weber's law).
    #[arg(long)]
    pub error: Option<f32>,
    /// Maximum cut size: nodes per gather point for lightcuts [default: a tenth of the
    /// lights, at least 1000] (paper: 1000), pairs per pixel for mdlc [default: 4000].
    #[arg(long)]
    pub max_cut: Option<u32>,
}

/// [`CutArgs`] as a flag group.
pub static CUT_FLAGS: Flags = Flags::of::<CutArgs>();

impl CutArgs {
    /// `(error, max_cut)`, validated; the defaults where the flags are absent.
    pub fn checked(&self, default_error: f32, default_max_cut: u32) -> Result<(f32, u32), String> {
        let error = self.error.unwrap_or(default_error);
        if !(error.is_finite() && error > 0.0) {
            return Err(format!("--error must be finite and > 0, got {error}"));
        }
        match self.max_cut {
            Some(0) => Err("--max-cut must be at least 1".into()),
            m => Ok((error, m.unwrap_or(default_max_cut))),
        }
    }
}

/// The cut methods' knob: the relative error threshold, from 5× the papers' 2% down to a
/// quarter of it (the default, [`crate::solver::lightcuts::DEFAULT_ERROR`], is finer).
pub const ERROR_KNOB: super::Knob = super::Knob {
    name: "error",
    flags: &["error"],
    defaults: &[0.1, 0.05, 0.02, 0.01, 0.005],
    apply: super::Apply::Settings,
    valid: |v| v.is_finite() && v > 0.0,
    rule: "finite and > 0",
};
