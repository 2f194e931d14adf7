//! The one way a method runs: [`solve`] over prepared [`Inputs`], or [`run`] over a
//! [`Frame`] (the pilot of `--target-error` swaps in its own gather points). Both run
//! the method's solver and then the spot stage, so spot lights are a light kind every
//! method receives.

use super::cut::spot::SpotMode;
use super::inputs::Inputs;
use super::{Frame, Settings, SolverStats};
use crate::film::region::Region;
use crate::film::Film;
use indicatif::ProgressBar;
use std::time::Instant;

/// A solved image.
pub struct Solved {
    /// The image, cropped to the region when there is one.
    pub film: Film,
    pub stats: SolverStats,
    /// Wall seconds of the solve (the method's own preparation, such as light trees or
    /// matrix rows, included).
    pub time_s: f64,
}

impl Inputs<'_> {
    /// What a solver reads of these inputs, over the pixels of `region` (`None`: all),
    /// the spot lights summed by `spot` ([`Inputs::spot_mode`]).
    pub fn frame<'a>(
        &'a self,
        spot: SpotMode,
        region: Option<Region>,
        progress: &'a ProgressBar,
    ) -> Frame<'a> {
        Frame {
            scene: self.scene,
            gather: &self.gather,
            lights: &self.lights,
            vis: self.vis(),
            seed: self.seed,
            spot,
            region,
            light_trees: self.trees.as_ref(),
            progress,
        }
    }
}

/// Runs `settings`' method over `inputs` for the pixels of `region` (the whole image for
/// `None`); `progress` advances per finished pixel.
pub fn solve(
    inputs: &Inputs<'_>,
    settings: &dyn Settings,
    region: Option<Region>,
    progress: &ProgressBar,
) -> Solved {
    let spot = inputs.spot_mode(settings);
    run(&inputs.frame(spot, region, progress), settings)
}

/// [`solve`] over a frame: the solver sees the whole gather buffer, then the spot stage
/// adds the spot lights' direct light, and the film returned is cropped to the frame's
/// region.
pub fn run(frame: &Frame<'_>, settings: &dyn Settings) -> Solved {
    let t = Instant::now();
    let (scene, gather) = (frame.scene, frame.gather);
    let mut film = Film::new(gather.width, gather.height);
    let mut stats = settings.solver().render(frame, &mut film);
    // Spot lights' direct light: its own accuracy setting, not the method's knob.
    let rows = frame.region.map_or(0..gather.height, |r| r.y0..r.y1);
    let w = gather.width;
    let points = gather.pixel_start[rows.end * w] - gather.pixel_start[rows.start * w];
    let (spot_rays, spot_cut) =
        super::cut::spot::add_direct(scene, gather, frame.vis, &mut film, rows, frame.spot);
    if !scene.spot_lights().is_empty() {
        stats.shadow_rays += spot_rays;
        stats
            .extra
            .insert("spot_shadow_rays".into(), spot_rays.into());
        let per_point = spot_cut as f64 / f64::from(points.max(1));
        stats.extra.insert("spot_avg_cut".into(), per_point.into());
    }
    let film = match frame.region {
        Some(r) => crate::film::region::crop(&film, r),
        None => film,
    };
    Solved {
        film,
        stats,
        time_s: t.elapsed().as_secs_f64(),
    }
}
