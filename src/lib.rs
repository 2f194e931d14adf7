//! manylight: an offline renderer for the many-light problem.
//!
//! The modules in the order data flows through a render ([`render::render`]):
//!
//! ```text
//! scene.toml | .pbrt | .xml ──scene::Scene::load──▶ Scene (triangles, materials, lights of every kind, camera, VPL settings)
//! Scene ──solver::prepare──▶ Inputs: memory check, visibility backend (embree | bvh | exhaustive),
//!                            VPLs (light::generate, or a file / preparation), gather points (gather::trace), clamp report
//! solver::METHODS[name] ──flags → Settings──▶ solver::solve(inputs, settings, region) ──▶ Film + SolverStats
//!                            (the method's solver, then the spot lights' direct light)
//! Film + stats ──render::report──▶ out.exr (metadata) + PNG + stats JSON (output::Outputs, one commit)
//! ```
//!
//! 1. [`scene`]: scene files (TOML, pbrt-v4, Mitsuba, OBJ, PLY) become a [`scene::Scene`].
//! 2. [`visibility`]: shadow rays and camera rays, batched (Embree, obvhs, exhaustive).
//! 3. [`light`]: all illumination as VPLs, their trees and shading.
//! 4. [`gather`]: the gather points of every pixel.
//! 5. [`solver`]: the prepared inputs, one folder per method plus a line of
//!    [`solver::METHODS`], and the one solve.
//! 6. [`render`]: one whole render (the pilot of `--target-error`, auxiliary layers,
//!    the statistics report).
//! 7. [`film`]: images, their metrics and files; [`output`]: outputs written together or
//!    not at all.
//!
//! Around the pipeline: [`batch`] splits a render into parts that merge bit for bit (Slurm
//! job arrays), [`sweep`] measures error against time, [`mod@bench`] prints the benchmark
//! tables, [`mod@reference`] is an independent path tracer, [`app`] and [`cli`] are the
//! commands, and [`math`] and [`util`] serve every stage.
//!
//! Nothing below [`solver`] knows about the command line ([`cli`], [`app`]); nothing in
//! [`scene`] or [`light`] imports from [`solver`]; no two top-level modules import each
//! other (`scripts/import-graph.py`).
//!
//! # Bibliography
//!
//! - A. Keller, "Instant Radiosity", SIGGRAPH 1997 — VPLs from light paths ([`light`]).
//! - B. Walter, S. Fernandez, A. Arbree, K. Bala, M. Donikian, D. P. Greenberg,
//!   "Lightcuts: A Scalable Approach to Illumination", SIGGRAPH 2005
//!   ([`solver::lightcuts`], [`light::tree`]).
//! - B. Walter, A. Arbree, K. Bala, D. P. Greenberg, "Multidimensional Lightcuts",
//!   SIGGRAPH 2006 — gather trees and the product graph ([`solver::mdlc`]).
//! - B. Walter, K. Bala, M. Kulkarni, K. Pingali, "Fast Agglomerative Clustering for
//!   Rendering", IEEE Symposium on Interactive Ray Tracing 2008, and D. Meister,
//!   J. Bittner, "Parallel Locally-Ordered Clustering for Bounding Volume Hierarchy
//!   Construction", IEEE TVCG 2018 — the light-tree build.
//! - E. P. Lafortune, Y. D. Willems, "Using the Modified Phong Reflectance Model for
//!   Physically Based Rendering", 1994 — the normalised Phong lobe ([`scene::material`]).
//! - Z. Wang, A. C. Bovik, H. R. Sheikh, E. P. Simoncelli, "Image Quality Assessment: From
//!   Error Visibility to Structural Similarity", IEEE TIP 2004 — SSIM ([`film::ssim`]).
//! - E. Reinhard, M. Stark, P. Shirley, J. Ferwerda, "Photographic Tone Reproduction for
//!   Digital Images", SIGGRAPH 2002 — the tone mapping before SSIM.
//! - P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström, M. D. Fairchild,
//!   "ꟻLIP: A Difference Evaluator for Alternating Images", HPG 2020, and P. Andersson,
//!   J. Nilsson, P. Shirley, T. Akenine-Möller, "Visualizing Errors in Rendered High Dynamic
//!   Range Images", Eurographics 2021 short papers — ꟻLIP and HDR-ꟻLIP ([`film::flip`]).
//! - M. Hašan, F. Pellacini, K. Bala, "Matrix Row-Column Sampling for the Many-Light
//!   Problem", SIGGRAPH 2007 ([`solver::mrcs`], [`solver::matrix`]).
//! - J. Ou, F. Pellacini, "LightSlice: Matrix Slice Sampling for the Many-Lights Problem",
//!   SIGGRAPH Asia 2011 ([`solver::lightslice`]).
//! - I. Georgiev, J. Křivánek, S. Popov, P. Slusallek, "Importance Caching for Complex
//!   Illumination", Eurographics 2012 ([`solver::importance_cache`]).
//! - I. Georgiev, P. Slusallek, "Simple and Robust Iterative Importance Sampling of Virtual
//!   Point Lights", Eurographics 2010 short paper ([`light::importance`]).
//! - A. J. Preetham, P. Shirley, B. Smits, "A Practical Analytic Model for Daylight",
//!   SIGGRAPH 1999 ([`light::sky`]); environment-map importance sampling as in pbrt
//!   ([`light::environment`]).
//! - M. Raab, D. Seibert, A. Keller, "Unbiased Global Illumination with Participating
//!   Media", Monte Carlo and Quasi-Monte Carlo Methods 2006 — VPLs at scattering events
//!   in media ([`scene::medium`], [`mod@light::generate`]).
//! - T. Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017 ([`math::Basis`]).
//! - R. L. Cook, T. Porter, L. Carpenter, "Distributed Ray Tracing", SIGGRAPH 1984 —
//!   motion blur by tracing each camera sample at its own shutter time ([`gather`],
//!   [`visibility::motion`], [`scene::motion`]).

// The pipeline, in the order data flows (one group each, so that the order stays).
pub mod scene;

pub mod visibility;

pub mod light;

pub mod gather;

pub mod solver;

pub mod render;

pub mod film;

pub mod output;

// Around it.
pub mod app;
pub mod batch;
pub mod bench;
pub mod cli;
pub mod math;
pub mod reference;
pub mod sweep;
pub mod util;
