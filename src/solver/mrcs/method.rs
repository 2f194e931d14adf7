//! MRCS as a line of the method table.

use super::{Mrcs, MrcsSettings};
use crate::solver::matrix::args::{check_dim, MatrixArgs, COLUMNS_KNOB, MATRIX_FLAGS};
use crate::solver::method::{args, Contender, Flags, Grows, Method, Settings};
use crate::solver::Solver;

/// MRCS's own flags (the column budget is shared with LightSlice: [`MatrixArgs`]).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "MRCS")]
pub struct MrcsArgs {
    /// Sampled rows (gather points) of the reduced matrix (paper: 300). The reduced
    /// matrix takes rows × lights × 4 bytes.
    #[arg(long, default_value_t = MrcsSettings::default().rows)]
    pub rows: usize,
}

static FLAGS: Flags = Flags::of::<MrcsArgs>();

pub static METHOD: Method = Method {
    name: "mrcs",
    about: "Matrix Row-Column Sampling (Hašan et al. 2007): 300 rows, 900 clustered columns",
    flags: &[&MATRIX_FLAGS, &FLAGS],
    defaults: || Box::new(MrcsSettings::default()),
    from_args,
    // Unbiased sampling of cluster representatives: right on average, one render off by
    // its sampling error.
    tolerance: 0.25,
    contenders: &[Contender {
        variant: "",
        vpls: 100_000,
        spp: 4,
        grows: Grows::Knob(300.0),
        clamp: None,
        guess: 0.3,
        settings: || Box::new(MrcsSettings::default()),
    }],
    knob: Some(COLUMNS_KNOB),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let mx: MatrixArgs = args(m)?;
    let own: MrcsArgs = args(m)?;
    Ok(Box::new(MrcsSettings {
        rows: check_dim("--rows", own.rows)?,
        columns: check_dim("--columns", mx.columns)?,
        ..Default::default()
    }))
}

impl Settings for MrcsSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(Mrcs { settings: *self })
    }

    /// The reduced matrix holds one f32 per (row, light).
    fn memory(&self, lights: u64, _points: u64) -> Vec<(&'static str, u64)> {
        let bytes = lights.saturating_mul(self.rows as u64).saturating_mul(4);
        vec![("reduced matrix", bytes)]
    }

    fn global_structures(&self) -> bool {
        true
    }

    fn set_knob(&mut self, value: f64) {
        self.columns = value as usize;
    }
}
