//! caustic's tooling around the renderer: [`compare`] renders a scene with each integrator
//! and measures their error against a reference (contact sheets, error images, convergence
//! plots, an HTML page); [`bench`](mod@bench) is the fixed benchmark suite of `caustic bench`;
//! with the `embree` feature, `embree` traces the same rays with Embree 3 as a yardstick.

#![warn(missing_docs)]

pub mod bench;
pub mod compare;
#[cfg(feature = "embree")]
pub mod embree;
