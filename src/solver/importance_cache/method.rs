//! Importance Caching as a line of the method table.

use super::{IcSettings, ImportanceCaching};
use crate::solver::matrix::args::check_dim;
use crate::solver::method::{args, Apply, Contender, Flags, Grows, Knob, Method, Settings};
use crate::solver::Solver;

/// Importance Caching's flags (Georgiev et al. 2012).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Importance caching")]
pub struct IcArgs {
    /// Records (gather points with a full, visibility-aware matrix row; at most 24 bytes
    /// per light each).
    #[arg(long, default_value_t = IcSettings::default().records)]
    pub records: usize,
    /// VPL samples (shadow rays) per gather point.
    #[arg(long, default_value_t = IcSettings::default().samples)]
    pub samples: usize,
    /// Nearest records mixed at a gather point.
    #[arg(long, default_value_t = IcSettings::default().neighbours)]
    pub ic_neighbours: usize,
    /// Baseline that samples lights proportionally to their power (same sample count, no
    /// records).
    #[arg(long)]
    pub sample_by_power: bool,
}

static FLAGS: Flags = Flags::of::<IcArgs>();

pub static METHOD: Method = Method {
    name: "importance-caching",
    about: "Importance Caching (Georgiev et al. 2012): cached visibility-aware VPL \
            distributions at records, mixed by MIS at every gather point",
    flags: &[&FLAGS],
    defaults: || Box::new(IcSettings::default()),
    from_args,
    // Unbiased Monte Carlo over the VPLs at 16 samples per gather point.
    tolerance: 0.25,
    contenders: &[Contender {
        variant: "",
        vpls: 50_000,
        spp: 4,
        grows: Grows::Knob(16.0),
        clamp: None,
        guess: 0.5,
        settings: || {
            Box::new(IcSettings {
                records: 1024,
                ..Default::default()
            })
        },
    }],
    knob: Some(Knob {
        name: "samples",
        flags: &["samples"],
        // VPL samples per gather point; Georgiev et al. 2012 render with tens to hundreds.
        defaults: &[1.0, 4.0, 16.0, 64.0],
        apply: Apply::Settings,
        valid: |v| (1.0..=1048576.0).contains(&v) && v.fract() == 0.0,
        rule: "a whole number in 1..=1048576",
    }),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let ic: IcArgs = args(m)?;
    Ok(Box::new(IcSettings {
        records: check_dim("--records", ic.records)?,
        samples: check_dim("--samples", ic.samples)?,
        neighbours: check_dim("--ic-neighbours", ic.ic_neighbours)?,
        sample_by_power: ic.sample_by_power,
        ..Default::default()
    }))
}

impl Settings for IcSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(ImportanceCaching { settings: *self })
    }

    /// At most three sparse distributions of 8 bytes per light per record, never more
    /// records than gather points.
    fn memory(&self, lights: u64, points: u64) -> Vec<(&'static str, u64)> {
        let records = if self.sample_by_power {
            0
        } else {
            (self.records as u64).min(points)
        };
        vec![(
            "importance records",
            records.saturating_mul(lights.saturating_mul(24).saturating_add(32)),
        )]
    }

    /// Records are stratified over the whole image: a render of a subset of the pixels
    /// would make every pilot pixel a record.
    fn global_structures(&self) -> bool {
        !self.sample_by_power
    }

    fn set_knob(&mut self, value: f64) {
        self.samples = value as usize;
    }
}
