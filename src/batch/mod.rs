//! Renders split for batch systems: image parts that merge bit for bit ([`part`]; Slurm
//! job arrays in `scripts/slurm/`) and preparations that compute the VPLs once for every
//! part ([`prep`]). A job's request is sized by [`crate::render::estimate`].

pub mod part;
pub mod prep;
