//! Multidimensional Lightcuts as a line of the method table.

use super::{Mdlc, MdlcSettings};
use crate::solver::cut::{CutArgs, CUT_FLAGS, ERROR_KNOB};
use crate::solver::method::{args, Contender, Grows, Method, Settings};
use crate::solver::Solver;

pub static METHOD: Method = Method {
    name: "mdlc",
    about: "Multidimensional Lightcuts (Walter et al. 2006): per-pixel gather tree × light \
            trees, pairs refined to the 0.4% threshold of the pixel estimate (paper: 2%)",
    flags: &[&CUT_FLAGS],
    defaults: || Box::new(MdlcSettings::default()),
    from_args,
    // Each pair is bounded at the threshold of the pixel estimate.
    tolerance: 0.05,
    // Several samples per pixel for little more than one (Walter et al. 2006); the second
    // row clamps the geometric term, its bias visible in the benchmark's mean column.
    contenders: &[
        Contender {
            variant: "",
            vpls: 1_000_000,
            spp: 4,
            grows: Grows::Spp,
            clamp: None,
            guess: 0.05,
            settings: || Box::new(MdlcSettings::default()),
        },
        Contender {
            variant: "--clamp 10",
            vpls: 1_000_000,
            spp: 4,
            grows: Grows::Spp,
            clamp: Some(10.0),
            guess: 0.05,
            settings: || Box::new(MdlcSettings::default()),
        },
    ],
    knob: Some(ERROR_KNOB),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let cut: CutArgs = args(m)?;
    let (error, max_cut) = cut.checked(
        MdlcSettings::default().error,
        MdlcSettings::default().max_cut,
    )?;
    Ok(Box::new(MdlcSettings {
        error,
        max_cut,
        ..Default::default()
    }))
}

impl Settings for MdlcSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(Mdlc { settings: *self })
    }

    fn memory(&self, lights: u64, points: u64) -> Vec<(&'static str, u64)> {
        vec![
            ("light tree", crate::light::tree::light_tree_bytes(lights)),
            ("gather trees and cuts", super::scratch_bytes(points, self)),
        ]
    }

    fn set_knob(&mut self, value: f64) {
        self.error = value as f32;
    }

    fn images(&self) -> Vec<(&'static str, f32)> {
        vec![("cut_size", self.max_cut as f32), ("error_bound", 1.0)]
    }
}
