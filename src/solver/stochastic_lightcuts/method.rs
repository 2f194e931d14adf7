//! Stochastic Lightcuts as a line of the method table.

use super::{StochasticLightcuts, StochasticSettings};
use crate::solver::method::{args, Apply, Contender, Flags, Grows, Knob, Method, Settings};
use crate::solver::Solver;

/// Stochastic Lightcuts' flags.
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Stochastic Lightcuts")]
pub struct StochasticArgs {
    /// Nodes per cut, each sampling one light of its cluster (one shadow ray each).
    #[arg(long, default_value_t = StochasticSettings::default().cut_size)]
    pub cut_size: u32,
    /// Seed of the light choices (the VPLs and gather points keep `--seed`): renders
    /// with different sample seeds are independent estimates of the same image.
    #[arg(long, default_value_t = StochasticSettings::default().sample_seed)]
    pub sample_seed: u64,
}

static FLAGS: Flags = Flags::of::<StochasticArgs>();

pub static METHOD: Method = Method {
    name: "stochastic-lightcuts",
    about: "Stochastic Lightcuts (Yuksel 2019): a cut of cluster bounds whose nodes sample \
            their light down the tree; unbiased, error falls with spp",
    flags: &[&FLAGS],
    defaults: || Box::new(StochasticSettings::default()),
    from_args,
    // Unbiased: one light per node of a 32-node cut.
    tolerance: 0.25,
    contenders: &[Contender {
        variant: "",
        vpls: 300_000,
        spp: 4,
        grows: Grows::Spp,
        clamp: None,
        guess: 0.3,
        settings: || Box::new(StochasticSettings::default()),
    }],
    knob: Some(Knob {
        name: "cut_size",
        flags: &["cut-size"],
        defaults: &[4.0, 16.0, 64.0, 256.0],
        apply: Apply::Settings,
        valid: |v| (1.0..=1048576.0).contains(&v) && v.fract() == 0.0,
        rule: "a whole number in 1..=1048576",
    }),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let a: StochasticArgs = args(m)?;
    if !(1..=1 << 20).contains(&a.cut_size) {
        return Err(format!(
            "--cut-size must be in 1..=1048576, got {}",
            a.cut_size
        ));
    }
    Ok(Box::new(StochasticSettings {
        cut_size: a.cut_size,
        sample_seed: a.sample_seed,
        ..Default::default()
    }))
}

impl Settings for StochasticSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(StochasticLightcuts { settings: *self })
    }

    fn memory(&self, lights: u64, _points: u64) -> Vec<(&'static str, u64)> {
        vec![("light tree", crate::light::tree::light_tree_bytes(lights))]
    }

    fn set_knob(&mut self, value: f64) {
        self.cut_size = value as u32;
    }
}
