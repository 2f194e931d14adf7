//! Lightcuts as a line of the method table: its flags, their validation, memory estimate
//! and knob.

use super::reconstruct::ReconstructSettings;
use super::{Lightcuts, LightcutsSettings};
use crate::solver::cut::{CutArgs, CUT_FLAGS, ERROR_KNOB};
use crate::solver::method::{args, Contender, Flags, Grows, Method, Settings};
use crate::solver::Solver;

/// Lightcuts' own flags (the cut flags are shared with MDLC: [`CutArgs`]).
#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Lightcuts")]
pub struct LightcutsArgs {
    /// Edge in pixels of the blocks whose gather points refine their cuts in lockstep, one
    /// shadow-ray batch per refinement step. Small blocks keep the cuts in flight in cache;
    /// the image does not depend on it.
    #[arg(long, default_value_t = LightcutsSettings::default().block, value_name = "PIXELS", alias = "cut-tile")]
    pub cut_block: usize,
    /// Light sets of at most this many VPLs are summed exactly (cuts would be a large
    /// share of them, and slower than the exact sum); 0 = always cut.
    #[arg(long, value_name = "N", default_value_t = LightcutsSettings::default().exact_below)]
    pub exact_below: u32,
    /// Reconstruction cuts (Walter et al. 2005): full cuts only at sparse image samples
    /// (corners of blocks, subdivided at geometric discontinuities); every other gather
    /// point reuses their cuts and visibility, tracing shadow rays only where the samples
    /// disagree. Pays off with several samples per pixel (`--spp`).
    #[arg(long)]
    pub reconstruct: bool,
    /// With --reconstruct: edge of the coarsest sample blocks, pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = ReconstructSettings::default().spacing)]
    pub recon_spacing: u32,
    /// With --reconstruct: smallest block edge reached by subdivision, pixels.
    #[arg(long, value_name = "PIXELS", default_value_t = ReconstructSettings::default().min_block)]
    pub recon_min_block: u32,
    /// With --reconstruct: how far apart (in frontal pixel footprints per block pixel)
    /// points may be and still share samples; smaller splits more on oblique surfaces.
    #[arg(long, value_name = "R", default_value_t = ReconstructSettings::default().reach)]
    pub recon_reach: f32,
}

static FLAGS: Flags = Flags::of::<LightcutsArgs>();

pub static METHOD: Method = Method {
    name: "lightcuts",
    about:
        "Lightcuts (Walter et al. 2005): light tree, bounded cluster error, 0.4% cut (paper: 2%)",
    flags: &[&CUT_FLAGS, &FLAGS],
    defaults: || Box::new(LightcutsSettings::default()),
    from_args,
    // The per-cluster error bound keeps the mean well inside 5%.
    tolerance: 0.05,
    contenders: &[
        Contender {
            variant: "",
            vpls: 300_000,
            spp: 1,
            grows: Grows::Spp,
            clamp: None,
            guess: 0.15,
            settings: || Box::new(LightcutsSettings::default()),
        },
        // Several samples per pixel for little more than one (Walter et al. 2005, Sec. 5).
        Contender {
            variant: "--reconstruct",
            vpls: 300_000,
            spp: 4,
            grows: Grows::Spp,
            clamp: None,
            guess: 0.3,
            settings: || {
                Box::new(LightcutsSettings {
                    reconstruct: Some(ReconstructSettings::default()),
                    ..Default::default()
                })
            },
        },
    ],
    knob: Some(ERROR_KNOB),
};

fn from_args(m: &clap::ArgMatches) -> Result<Box<dyn Settings>, String> {
    let cut: CutArgs = args(m)?;
    let lc: LightcutsArgs = args(m)?;
    let (error, max_cut) = cut.checked(
        LightcutsSettings::default().error,
        LightcutsSettings::default().max_cut,
    )?;
    for (name, v) in [
        ("--recon-spacing", lc.recon_spacing),
        ("--recon-min-block", lc.recon_min_block),
    ] {
        if !(1..=4096).contains(&v) {
            return Err(format!("{name} must be in 1..=4096, got {v}"));
        }
    }
    if !(lc.recon_reach.is_finite() && lc.recon_reach > 0.0) {
        return Err(format!(
            "--recon-reach must be finite and > 0, got {}",
            lc.recon_reach
        ));
    }
    let rd = ReconstructSettings::default();
    if !lc.reconstruct
        && (lc.recon_spacing != rd.spacing
            || lc.recon_min_block != rd.min_block
            || lc.recon_reach != rd.reach)
    {
        return Err(
            "--recon-spacing, --recon-min-block and --recon-reach need --reconstruct".into(),
        );
    }
    if lc.cut_block == 0 {
        return Err("--cut-block must be at least 1".into());
    }
    Ok(Box::new(LightcutsSettings {
        error,
        max_cut,
        block: lc.cut_block,
        exact_below: lc.exact_below,
        reconstruct: lc.reconstruct.then_some(ReconstructSettings {
            spacing: lc.recon_spacing,
            min_block: lc.recon_min_block,
            reach: lc.recon_reach,
        }),
    }))
}

impl Settings for LightcutsSettings {
    fn method(&self) -> &'static Method {
        &METHOD
    }

    fn solver(&self) -> Box<dyn Solver> {
        Box::new(Lightcuts { settings: *self })
    }

    fn memory(&self, lights: u64, _points: u64) -> Vec<(&'static str, u64)> {
        vec![("light tree", crate::light::tree::light_tree_bytes(lights))]
    }

    fn set_knob(&mut self, value: f64) {
        self.error = value as f32;
    }

    fn images(&self) -> Vec<(&'static str, f32)> {
        vec![("cut_size", self.cut_limit(0) as f32), ("error_bound", 1.0)]
    }
}
