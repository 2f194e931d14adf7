//! Brute force as a line of the method table: no flags; its sweep knob is the fraction of
//! the VPLs it sums.

use super::BruteForce;
use crate::solver::cut::spot::SpotMode;
use crate::solver::method::{Apply, Contender, Grows, Knob, Method, Settings};
use crate::solver::Solver;

pub static METHOD: Method = Method {
    name: "brute",
    about: "Exact sum over all lights, one shadow ray per light and gather point",
    flags: &[],
    defaults: || Box::new(BruteForce::default()),
    from_args: |_| Ok(Box::new(BruteForce::default())),
    // The exact sum: the reference of the others.
    tolerance: 1e-6,
    contenders: &[Contender {
        variant: "",
        vpls: 250,
        spp: 4,
        grows: Grows::Vpls,
        clamp: None,
        guess: 8.0,
        settings: || Box::new(BruteForce::default()),
    }],
    knob: Some(Knob {
        name: "vpl_fraction",
        flags: &[],
        defaults: &[1.0 / 64.0, 1.0 / 16.0, 0.25, 1.0],
        apply: Apply::LightFraction,
        valid: |v| v > 0.0 && v <= 1.0,
        rule: "in (0, 1]",
    }),
};

impl Settings for BruteForce {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(*self)
    }

    /// The reference sums every spot at every point too.
    fn default_spot(&self) -> SpotMode {
        SpotMode::Exact
    }
}
