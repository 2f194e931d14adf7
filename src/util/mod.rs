//! What every stage uses and none owns: errors with their file and line ([`error`]),
//! bounds on what a file or flag may ask for ([`limits`]), log output ([`logging`]),
//! memory estimates checked before large allocations ([`memory`]), the worker pool
//! ([`pool`]), bounded file reading ([`input`]) and the provenance every output records
//! ([`provenance`]).

pub mod error;
pub mod input;
pub mod limits;
pub mod logging;
pub mod memory;
pub mod pool;
pub mod provenance;
