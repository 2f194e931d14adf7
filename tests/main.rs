//! The integration suite: one binary (faster to link), one module per topic.

mod analytic;
mod backends;
mod bad_input;
mod cli;
mod common;
mod effects;
mod environment;
mod hard_cases;
mod importance_cache;
mod lightcuts;
mod limits;
mod matrix;
mod mdlc;
mod media;
mod motion;
mod mutation;
mod outputs;
mod pbrt;
mod properties;
mod reconstruct;
mod solvers;
mod sweep;
mod tiles;
mod vpl_distribution;
