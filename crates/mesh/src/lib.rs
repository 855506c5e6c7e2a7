//! Triangle meshes for isoscope: reading (OFF, OBJ, PLY, glTF), validation and repair with a
//! report, connectivity from unoriented edges, geometry, normalisation, decimation with shared
//! topology, Euclidean farthest-point sampling, writing (OFF, OBJ, PLY with per-vertex fields,
//! glTF), and procedural shapes with known geodesics, symmetry and correspondence.
//!
//! ```
//! use isoscope_mesh::{Topology, shapes};
//!
//! // A geodesic sphere with 10·f² + 2 vertices and its exact geodesics.
//! let sphere = shapes::icosphere(1.0, 10);
//! assert_eq!(sphere.mesh.vertex_count(), 1002);
//! let topo = Topology::build(&sphere.mesh);
//! assert!(topo.is_closed() && topo.genus() == Some(0));
//! let quarter = sphere.exact_geodesic(0, sphere.symmetry[0] as usize);
//! assert!(quarter.is_some());
//! ```
//!
//! ```
//! use isoscope_mesh::{RepairOptions, load};
//!
//! // Broken files are errors naming the file and the element, never panics.
//! let dir = std::env::temp_dir().join("isoscope-doc");
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("bad.off");
//! std::fs::write(&path, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n").unwrap();
//! let err = load(&path, &RepairOptions::default()).unwrap_err().to_string();
//! assert!(err.ends_with("bad.off:6: face 0: vertex index 9 out of range (the mesh has 3 vertices)"));
//! ```
//!
//! Not here: geodesic distances (`isoscope-geodesic`), spectra, analysis, rendering.

// Index loops over xyz components and parallel arrays read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

mod argument;
mod csr;
mod decimate;
mod error;
pub mod io;
mod normalize;
pub mod orientation;
pub mod repair;
mod sampling;
pub mod shapes;
mod topology;
pub mod trimesh;

pub use argument::load_argument;
pub use csr::Csr;
pub use decimate::{Decimation, decimate, decimate_shared};
pub use error::{Location, MeshError, Result};
pub use io::{Format, LoadedMesh, SaveOptions, VertexField, load, load_with_fields, save};
pub use normalize::{Normalization, normalize};
pub use repair::{RawMesh, RepairOptions, RepairReport, repair};
pub use sampling::farthest_point_sampling;
pub use shapes::Shape;
pub use topology::Topology;
pub use trimesh::{TriMesh, VertexAreaKind};
