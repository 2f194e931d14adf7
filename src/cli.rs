//! Command-line interface (clap derive); the doc comments are the `--help` text.

use crate::solver::{Method, MethodArgs, MethodParser, TABLE};
use crate::sweep::Metric;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "manylight",
    version,
    about = "Offline many-light renderer: VPLs rendered by brute force and scalable many-light methods"
)]
pub struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// More messages: phase timings (-v), everything (-vv). `RUST_LOG` (env_logger's
    /// syntax, e.g. `warn` or `manylight=debug`) overrides this and `-q`.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Warnings and errors only: no progress, notes or summary.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// Hands the global `-q` to the commands that print progress of their own.
    pub fn propagate_quiet(&mut self) {
        match &mut self.command {
            Command::Render(a) => a.quiet = self.quiet,
            Command::Sweep(a) => a.quiet = self.quiet,
            Command::Prepare(a) => a.quiet = self.quiet,
            _ => {}
        }
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to a linear OpenEXR image (plus optional PNG and stats JSON).
    Render(Box<RenderArgs>),
    /// Render every method over its accuracy knob on identical VPLs and gather points;
    /// write DIR/results.csv and the plot DIR/error_vs_time.png.
    Sweep(Box<SweepArgs>),
    /// Run the benchmark suite and print its report (Markdown tables): visibility
    /// throughput, error against time with speedup at equal error, VPL scaling with peak
    /// memory, 1 vs all threads.
    Bench {
        /// Smaller images, fewer lights, one repetition (about a minute).
        #[arg(long)]
        quick: bool,
        /// Also write DIR/bench.md and each scene's sweep (results.csv, error_vs_time.png).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run only these sections (repeatable or comma-separated; default: all).
        #[arg(long, value_enum, value_delimiter = ',')]
        section: Vec<crate::bench::Section>,
    },
    /// Generate a scene's VPLs once and write them, with the scene's hash and seed, for
    /// `render --load-prep` (so the N tasks of an array job do not each regenerate them).
    Prepare(Box<PrepareArgs>),
    /// Assemble the partial images of `render --part K/N` into one image; refuses parts of
    /// different renders (scene, seed, method, settings, VPL set) and overlapping or
    /// missing parts.
    Merge {
        /// The partial EXRs (any order).
        #[arg(required = true, num_args = 1..)]
        parts: Vec<PathBuf>,
        /// The merged image (linear OpenEXR).
        #[arg(long, short, value_name = "OUT.exr")]
        out: PathBuf,
        /// Also write a tone-mapped PNG.
        #[arg(long, value_name = "FILE.png")]
        png: Option<PathBuf>,
    },
    /// Print a scene's triangles, emitters, lights and bounds.
    Info {
        /// Scene file (TOML, pbrt-v4 `.pbrt`, or Mitsuba 3/0.6 `.xml`).
        scene: PathBuf,
        /// Files the scene names but that cannot be read are errors (see `render --strict`).
        #[arg(long)]
        strict: bool,
        /// Skip what pbrt-v4 does not know with a warning (see `render --lenient`).
        #[arg(long, conflicts_with = "strict")]
        lenient: bool,
    },
    /// Compare an image against a reference: relative errors (mean, MSE, RMSE, p99, max,
    /// fraction above 2%, mean over 8×8 blocks), SSIM, ꟻLIP, mean RGB and its relative
    /// difference. A reference k times the image's size on both axes (integer k ≥ 2) is
    /// box-filtered k×k down to it first.
    Diff {
        /// The image to assess (EXR).
        image: PathBuf,
        /// The reference (EXR): the image's size, or k times it on both axes.
        reference: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Only check that the pixel data are bit-identical (metadata ignored); exit 1
        /// naming the first differing pixel when they are not (2 for errors).
        #[arg(long)]
        exact: bool,
        /// Write a false-colour image of the per-pixel relative error.
        #[arg(long, value_name = "FILE.png")]
        error_image: Option<PathBuf>,
        /// Multiply the relative error by this before colouring (the Lightcuts paper
        /// shows "error ×16").
        #[arg(long, default_value_t = 16.0)]
        error_scale: f32,
        /// Write one PNG of three panels at the image's size: reference (box-filtered when
        /// larger) | image | the false-colour error of --error-image.
        #[arg(long, value_name = "FILE.png", conflicts_with = "exact")]
        side_by_side: Option<PathBuf>,
        /// Exposure in stops of the reference and image panels of --side-by-side (pixel
        /// values are multiplied by 2^exposure, as by `render --exposure`).
        #[arg(
            long,
            default_value_t = 0.0,
            allow_hyphen_values = true,
            requires = "side_by_side"
        )]
        exposure: f32,
    },
}

/// Visibility backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// Debian's Embree 3 (needs libembree-dev at build time).
    Embree,
    /// Pure-Rust obvhs CWBVH.
    Bvh,
    /// Every ray against every triangle (tiny scenes and tests only).
    #[value(alias = "brute")]
    Exhaustive,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (TOML, pbrt-v4 `.pbrt`, or Mitsuba 3/0.6 `.xml`).
    pub scene: PathBuf,
    /// Many-light method [default: the scene's `[render] method`, else brute]; each
    /// method's flags are listed under its heading and refused with another method.
    #[arg(long, value_parser = MethodParser(TABLE))]
    pub method: Option<&'static Method>,
    /// Visibility backend [default: embree when built with it, else bvh].
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Output image (linear OpenEXR with metadata).
    #[arg(
        long,
        short,
        value_name = "OUT.exr",
        required_unless_present = "estimate"
    )]
    pub out: Option<PathBuf>,
    /// Measure instead of rendering: write as JSON (`-`: standard output) the memory this
    /// render needs (the estimate checked before rendering, and a pilot's peak resident
    /// set) and its wall time, fitted from a pilot that runs every stage but shades only a
    /// sixteenth of the rows (at least 16). Writes nothing else: the output flags are
    /// accepted and ignored, so that a task's own command line can be measured.
    #[arg(long, value_name = "FILE.json")]
    pub estimate: Option<PathBuf>,
    /// Also write a tone-mapped sRGB PNG (default path: OUT with extension .png; give
    /// another as `--png FILE.png` or `--png=FILE.png`).
    #[arg(long, value_name = "FILE.png", num_args = 0..=1)]
    pub png: Option<Option<PathBuf>>,
    /// Exposure for the PNG in stops (pixel values are multiplied by 2^exposure).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: f32,
    /// Write statistics (times, VPL counts, shadow rays) as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Camera samples per pixel, jittered and stratified when > 1 [default: the scene's
    /// `[render] spp`, else 1].
    #[arg(long)]
    pub spp: Option<usize>,
    /// Save the VPLs used to this file (binary format in docs/cli.md).
    #[arg(long, value_name = "FILE")]
    pub save_vpls: Option<PathBuf>,
    /// Use the VPLs from this file instead of generating them.
    #[arg(long, value_name = "FILE")]
    pub load_vpls: Option<PathBuf>,
    /// Use the VPLs of a `manylight prepare` file; refused when it was prepared for another
    /// scene, seed or VPL option.
    #[arg(long, value_name = "PREP.bin", conflicts_with = "load_vpls")]
    pub load_prep: Option<PathBuf>,
    /// Render only part K of N (0 <= K < N; row bands of the image) to a partial EXR that
    /// records its region; `manylight merge` assembles the parts into the image a single
    /// render gives, bit for bit.
    #[arg(long, value_name = "K/N", alias = "tile")]
    pub part: Option<String>,
    /// Choose the method's accuracy knob for this mean relative error against the exact
    /// sum over the same VPLs, by a pilot render of a stratified sixteenth of the pixels;
    /// the stats report the estimate and its 95% confidence interval.
    #[arg(long, value_name = "E")]
    pub target_error: Option<f64>,
    /// Relative error of the spot lights' direct light, summed by a lightcut over the
    /// spots for every method; 0 = every spot at every point [default: 0 for brute,
    /// else 0.02].
    #[arg(long, value_name = "E")]
    pub spot_error: Option<f32>,
    /// Write a false-colour PNG of the cut size per pixel (lightcuts and mdlc; legend in
    /// docs/methods.md).
    #[arg(long, value_name = "FILE.png")]
    pub cut_image: Option<PathBuf>,
    /// Write the per-pixel upper bound of the approximation error (sum of the cut's node
    /// bounds, summed over the RGB channels) as an EXR (lightcuts and mdlc).
    #[arg(long, value_name = "FILE.exr")]
    pub bound_image: Option<PathBuf>,
    /// Extra layers in OUT, comma-separated: cut, bound (the methods that report them, as
    /// --cut-image and --bound-image), albedo, normal, depth; channels and meanings in
    /// docs/cli.md.
    #[arg(long, value_name = "LIST")]
    pub aovs: Option<String>,
    /// With --part: render even when OUT already holds this part, made from the same
    /// inputs (equal SHA-256 digests) with the same settings (by default it is skipped).
    #[arg(long)]
    pub force: bool,
    /// The global `-q` ([`Cli::propagate_quiet`]).
    #[arg(skip)]
    pub quiet: bool,
    // The flattened groups come last: each sets the help heading of what follows it.
    #[command(flatten)]
    pub scene_overrides: SceneOverrideArgs,
    #[command(flatten)]
    pub methods: MethodArgs,
}

/// `manylight prepare`: the scene options that decide the VPLs (as `render` has them).
#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// Scene file (TOML, pbrt-v4 `.pbrt`, or Mitsuba 3/0.6 `.xml`).
    pub scene: PathBuf,
    /// The preparation file.
    #[arg(long, short, value_name = "PREP.bin")]
    pub out: PathBuf,
    /// Visibility backend [default: embree when built with it, else bvh].
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Also build and store the light trees (Lightcuts reuses them; ~5 s per 10⁶ VPLs
    /// saved per task, 64 B per node in the file).
    #[arg(long)]
    pub light_tree: bool,
    /// The global `-q` ([`Cli::propagate_quiet`]).
    #[arg(skip)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene_overrides: SceneOverrideArgs,
}

/// `manylight sweep`: error against time.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scene file (TOML, pbrt-v4 `.pbrt`, or Mitsuba 3/0.6 `.xml`).
    pub scene: PathBuf,
    /// Methods to sweep, comma-separated. Knobs: brute `vpl_fraction` (1/64, 1/16, 1/4, 1:
    /// a stratified subset of the VPLs, scaled up), lightcuts and mdlc `error` (0.1 …
    /// 0.005), mrcs and lightslice `columns`, importance-caching `samples`; the methods'
    /// other flags apply to every run.
    #[arg(long, value_parser = MethodParser(TABLE), value_delimiter = ',', default_values = ["brute", "lightcuts"])]
    pub methods: Vec<&'static Method>,
    /// Output directory (results.csv, error_vs_time.png, reference.exr).
    #[arg(long, short, value_name = "DIR")]
    pub out: PathBuf,
    /// Measure against this image instead of a brute-force render over the same VPLs.
    #[arg(long, value_name = "EXR")]
    pub reference: Option<PathBuf>,
    /// Knob values for one method instead of its defaults, e.g. `lightcuts=0.01,0.02`
    /// (repeatable).
    #[arg(long = "values", value_name = "METHOD=V,V,...")]
    pub values: Vec<String>,
    /// The error plotted and used for the Pareto front.
    #[arg(long, value_enum, default_value_t = Metric::MeanRelError)]
    pub metric: Metric,
    /// Renders per run; the median time is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Also write each run's image as DIR/METHOD_VALUE.exr.
    #[arg(long)]
    pub images: bool,
    /// Visibility backend [default: embree when built with it, else bvh].
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Camera samples per pixel [default: the scene's `[render] spp`, else 1].
    #[arg(long)]
    pub spp: Option<usize>,
    /// Use the VPLs from this file instead of generating them.
    #[arg(long, value_name = "FILE")]
    pub load_vpls: Option<PathBuf>,
    /// The global `-q` ([`Cli::propagate_quiet`]).
    #[arg(skip)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene_overrides: SceneOverrideArgs,
    #[command(flatten)]
    pub method_flags: MethodArgs,
}

/// Command-line values that override the scene file (shared by `render`, `prepare` and
/// `sweep`).
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Scene (overrides the scene file)")]
pub struct SceneOverrideArgs {
    /// Target VPL count (overrides `[vpl] count`).
    #[arg(long)]
    pub vpls: Option<usize>,
    /// Light-path bounces that deposit indirect VPLs, 0 = direct only (overrides `[vpl] max_bounces`).
    #[arg(long)]
    pub bounces: Option<u32>,
    /// Clamp of the VPL geometric term in 1/m² (overrides `[vpl] clamp`).
    #[arg(long)]
    pub clamp: Option<f32>,
    /// VPL distribution (overrides `[vpl] distribution`): every light-path VPL, or VPLs kept
    /// by their estimated contribution to the image (Georgiev & Slusallek 2010).
    #[arg(long, value_enum)]
    pub vpl_distribution: Option<crate::scene::VplDistribution>,
    /// Image width (overrides `[camera] width`).
    #[arg(long)]
    pub width: Option<usize>,
    /// Image height (overrides `[camera] height`).
    #[arg(long)]
    pub height: Option<usize>,
    /// Seed of the VPLs (overrides `[vpl] seed`), and of the render too unless
    /// --render-seed or `[render] seed` gives that one.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Seed of the camera samples' jitter and the solvers' sampling, the VPLs kept
    /// (overrides `[render] seed`; default: the VPL seed).
    #[arg(long)]
    pub render_seed: Option<u64>,
    /// A texture, include or environment image that a pbrt or Mitsuba scene names but
    /// that cannot be read is an error (exit 2), not a warning with a constant instead.
    #[arg(long)]
    pub strict: bool,
    /// In a pbrt-v4 scene, an unknown directive, parameter or type name is skipped with a
    /// warning. Without it such names are errors (exit 2), as pbrt-v4 itself refuses them:
    /// a misspelt `Shape` or parameter would otherwise render a different scene. Cannot be
    /// combined with --strict.
    #[arg(long, conflicts_with = "strict")]
    pub lenient: bool,
}

impl SceneOverrideArgs {
    /// The scene-file overrides these flags make.
    pub fn overrides(&self) -> crate::scene::Overrides {
        crate::scene::Overrides {
            spp: None,
            width: self.width,
            height: self.height,
            vpls: self.vpls,
            bounces: self.bounces,
            seed: self.seed,
            render_seed: self.render_seed,
            clamp: self.clamp,
            distribution: self.vpl_distribution,
            strict: self.strict,
            lenient: self.lenient,
        }
    }
}
