//! The subcommands of the `caustic` binary.

pub mod bench;
pub mod check;
pub mod common;
pub mod compare;
pub mod denoise;
pub mod input;
pub mod merge;
pub mod output;
pub mod photons;
pub mod render;
pub mod time;
