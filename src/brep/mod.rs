//! Boundary representations for CAD exchange: the solid as truck topology (vertices, edges
//! and faces shared between neighbours, with truck-geometry curves and surfaces), checked
//! with truck's shell condition and written as STEP by [`crate::io::step`].
//!
//! [`faceted`] keeps the polygons (planar faces, line edges).

pub mod faceted;

pub use faceted::{faceted_solid, FacetedBrep, FacetedError, FacetedOptions, StepFigures};
