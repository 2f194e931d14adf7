//! manylight: an offline renderer for the many-light problem.
//!
//! One render, stage by stage (each a plain function or a small type; see
//! [`render::render`]):
//!
//! ```text
//! scene.toml | scene.pbrt | scene.xml ──scene::Scene::load──▶ Scene (triangles, materials, emitters, camera, VPL settings, warnings)
//! Scene ──visibility::build(kind)──▶ Box<dyn Visibility>   (embree | bvh | brute)
//! Scene + vis ──light::generate──▶ LightSet (omni / oriented / directional arrays)
//! Scene + vis ──gather::trace──▶ GatherBuffer (gather points per pixel)
//! solver::METHODS[name] ──flags → Settings──▶ Box<dyn Solver> ──render(Frame)──▶ Film + SolverStats
//! Film + stats ──report::RenderReport──▶ out.exr (metadata) + PNG + stats JSON (output::Outputs, one commit)
//! ```
//!
//! A method is a folder of [`solver`] plus a line of [`solver::METHODS`]; the cut methods
//! share [`solver::cut`], the matrix methods [`solver::matrix`]. [`app`] holds the
//! commands behind the binary's subcommands.
//!
//! [`aov`] adds auxiliary layers (cut size, error bound, albedo, normal, depth) to the EXR.
//!
//! [`part`] and [`prep`] split a render into parts that merge bit for bit (Slurm job
//! arrays: `scripts/slurm/`); [`mod@reference`] is an independent path tracer; [`memory`]
//! refuses renders that cannot fit before they allocate, and [`estimate`] measures a
//! render's memory and time for a batch job's request.
//!
//! [`sweep`] runs methods over their accuracy knobs on shared inputs and [`plot`] draws
//! error against time; `manylight bench` ([`mod@bench`]) prints the benchmark table.
//!
//! Nothing below [`solver`] knows about the command line ([`cli`], [`app`]); nothing in
//! [`scene`] or [`light`] imports from [`solver`].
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

pub mod aov;
pub mod app;
pub mod bench;
pub mod cli;
pub mod error;
pub mod estimate;
pub mod film;
pub mod gather;
pub mod input;
pub mod light;
pub mod limits;
pub mod logging;
pub mod math;
pub mod memory;
pub mod output;
pub mod part;
pub mod plot;
pub mod pool;
pub mod prep;
pub mod provenance;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene;
pub mod solver;
pub mod sweep;
pub mod target;
pub mod visibility;
