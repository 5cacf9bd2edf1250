//! Boundary representations for CAD exchange: the solid as truck topology (vertices, edges
//! and faces shared between neighbours, with truck-geometry curves and surfaces), checked
//! with truck's shell condition.
//!
//! [`smooth`] fits the measured sheet with B-spline surfaces ([`bspline`]) and closes it with
//! planar caps and walls (and the cut-off cylinder in scene mode).

pub mod bspline;
pub mod smooth;

pub use smooth::{default_net, smooth_solid, Fit, SmoothBrep, SmoothError, SmoothOptions};
