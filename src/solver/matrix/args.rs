//! What the matrix methods (MRCS and LightSlice) share on the command line: the column
//! budget `--columns` ([`MatrixArgs`]), the bound every count flag of theirs is held to
//! ([`check_dim`]) and their sweep knob ([`COLUMNS_KNOB`]).

use crate::solver::{Apply, Flags, Knob};

/// The largest row, column, slice, record or neighbour count a flag may ask for.
pub const MAX_DIM: usize = 1 << 20;

/// The column budget flag of MRCS and LightSlice.
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "MRCS and LightSlice")]
pub struct MatrixArgs {
    /// Column budget: MRCS clusters, each rendered by one light (paper: 900); LightSlice
    /// clusters per slice after refinement.
    #[arg(long, default_value_t = crate::solver::mrcs::MrcsSettings::default().columns)]
    pub columns: usize,
}

/// [`MatrixArgs`] as a flag group.
pub static MATRIX_FLAGS: Flags = Flags::of::<MatrixArgs>();

/// Refuses a count outside `1..=MAX_DIM`, naming the flag.
pub fn check_dim(flag: &str, v: usize) -> Result<usize, String> {
    if (1..=MAX_DIM).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{flag} must be in 1..={MAX_DIM}, got {v}"))
    }
}

/// The matrix methods' knob: the column budget (Hašan et al. 2007 render 300 rows and
/// 900 columns in most scenes).
pub const COLUMNS_KNOB: Knob = Knob {
    name: "columns",
    flags: &["columns"],
    defaults: &[100.0, 300.0, 900.0, 2700.0],
    apply: Apply::Settings,
    valid: |v| v >= 1.0 && v.fract() == 0.0,
    rule: "a whole number >= 1",
};
