//! Boundary representations for CAD exchange: the solid as truck topology (vertices, edges
//! and faces shared between neighbours, with truck-geometry curves and surfaces), checked
//! with truck's shell condition and written as STEP by [`crate::io::step`].
//!
//! [`faceted`] keeps the polygons (planar faces, line edges); [`smooth`] fits the measured
//! sheet with B-spline surfaces ([`bspline`]) and closes it with planar caps and walls (and
//! the cut-off cylinder in scene mode).

pub mod bspline;
pub mod faceted;
pub mod smooth;

pub use faceted::{faceted_solid, FacetedBrep, FacetedError, FacetedOptions, StepFigures};
pub use smooth::{default_net, smooth_solid, Fit, SmoothBrep, SmoothError, SmoothOptions};
