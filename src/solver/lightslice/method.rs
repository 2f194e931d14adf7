//! LightSlice as a line of the method table.

use super::{LightSlice, LightSliceSettings};
use crate::solver::matrix::args::{check_dim, MatrixArgs, COLUMNS_KNOB, MATRIX_FLAGS};
use crate::solver::method::{args, Contender, Flags, Grows, Knob, Method, Settings};
use crate::solver::Solver;

/// Largest `--defensive` share.
const MAX_DEFENSIVE: f64 = 1e6;

/// LightSlice's own flags (the column budget is shared with MRCS: [`MatrixArgs`]).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "LightSlice")]
pub struct LightSliceArgs {
    /// Slices (gather points clustered by position and normal), one reduced-matrix row
    /// each.
    #[arg(long, default_value_t = LightSliceSettings::default().slices)]
    pub slices: usize,
    /// Global clusters before the per-slice refinement [default: columns / 3].
    #[arg(long)]
    pub global_columns: Option<usize>,
    /// Nearest slices (itself included) whose rows refine a slice's clusters.
    #[arg(long, default_value_t = LightSliceSettings::default().neighbours)]
    pub neighbours: usize,
    /// Share of the global column norm in each slice's representative pdf (0 = the
    /// paper's local norm only, which loses lights dark on the neighbour rows).
    #[arg(long, default_value_t = LightSliceSettings::default().defensive)]
    pub defensive: f64,
}

static FLAGS: Flags = Flags::of::<LightSliceArgs>();

pub static METHOD: Method = Method {
    name: "lightslice",
    about: "LightSlice (Ou & Pellacini 2011): slices by position and normal, per-slice clusters",
    flags: &[&MATRIX_FLAGS, &FLAGS],
    defaults: || Box::new(LightSliceSettings::default()),
    from_args,
    // Unbiased sampling of cluster representatives, as MRCS.
    tolerance: 0.25,
    contenders: &[Contender {
        variant: "",
        vpls: 100_000,
        spp: 4,
        grows: Grows::Knob(100.0),
        clamp: None,
        guess: 0.3,
        settings: || Box::new(LightSliceSettings::default()),
    }],
    // The knob sets the global columns too.
    knob: Some(Knob {
        flags: &["columns", "global-columns"],
        ..COLUMNS_KNOB
    }),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let mx: MatrixArgs = args(m)?;
    let own: LightSliceArgs = args(m)?;
    let columns = check_dim("--columns", mx.columns)?;
    let global_columns = check_dim(
        "--global-columns",
        own.global_columns.unwrap_or((columns / 3).max(1)),
    )?;
    if global_columns > columns {
        return Err(format!(
            "--global-columns ({global_columns}) must not exceed --columns ({columns})"
        ));
    }
    // A share of the global norm: beyond 10⁶ the pdf is the global norm's alone, and far
    // larger values overflow the weights.
    if !(0.0..=MAX_DEFENSIVE).contains(&own.defensive) {
        return Err(format!(
            "--defensive must be in 0..=1e6, got {}",
            own.defensive
        ));
    }
    Ok(Box::new(LightSliceSettings {
        slices: check_dim("--slices", own.slices)?,
        neighbours: check_dim("--neighbours", own.neighbours)?,
        global_columns,
        columns,
        defensive: own.defensive,
        ..Default::default()
    }))
}

impl Settings for LightSliceSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(LightSlice { settings: *self })
    }

    /// One reduced-matrix row of f32 per slice and light.
    fn memory(&self, lights: u64, _points: u64) -> Vec<(&'static str, u64)> {
        let bytes = lights.saturating_mul(self.slices as u64).saturating_mul(4);
        vec![("slice rows", bytes)]
    }

    fn global_structures(&self) -> bool {
        true
    }

    fn set_knob(&mut self, value: f64) {
        self.columns = value as usize;
        self.global_columns = (value as usize / 3).max(1);
    }
}
