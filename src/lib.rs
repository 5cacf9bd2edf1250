//! # orgmesh — topology-first solids from cylindrical range scans
//!
//! A turntable or head scanner measures, at height step `i` and angle step `j`, the radial
//! distance `r[i][j]` of the surface from the axis. orgmesh assigns the face connectivity on a
//! prototype unit cylinder from the grid alone, then slides each vertex along its radial line
//! to the measured distance (Doi & Sato, ICINCO 2005). Noise moves points, never connectivity.
//!
//! Modules, in their one-way dependency order:
//! [`grid`], [`scan`] (data model) → [`topology`] (face listings) → [`geometry`] (`(r, θ, z)`
//! to points) → [`mesh`], [`solid`] (assembly and validity) → [`ops`] (matrix operators) → [`pipeline`] → [`io`] → CLI.
//! [`synth`] makes analytic test scans (the demo uses one); [`scanner`] (an operator) ray-casts
//! a mesh into a scan.

pub mod brep;
pub mod geometry;
pub mod grid;
pub mod io;
pub mod mesh;
pub mod ops;
pub mod pipeline;
pub mod register;
pub mod render;
pub mod restore;
pub mod scan;
pub mod scanner;
pub mod solid;
pub mod synth;
pub mod topology;
pub mod watermark;
mod vec3;

pub use grid::{CellIdx, Closure, GridSpec, Sampling, VertexId};
pub use mesh::{FaceTag, PolyList, PolyMesh};
pub use pipeline::{reconstruct, Dropouts, Misses, ReconstructError, ReconstructOptions, Reconstruction, Regions, Warning};
pub use geometry::{Axis, ScanFrame};
pub use scanner::{scan_mesh, NoiseOptions, ScanOptions, Scanner, ScannerError, VirtualScan};
pub use scan::{voids::VoidPolicy, SampleStatus, Scan, ScanMeta};
pub use solid::validity::{analyze, analyze_with, AnalyzeOptions, Condition, MeshReport};
pub use solid::{CapStyle, Mode};
pub use topology::{MeshKind, Topology};
