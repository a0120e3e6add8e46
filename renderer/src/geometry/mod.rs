//! Geometry: triangle meshes and their mass properties, the BVH, analytic bodies.

pub mod body;
pub mod bvh;
pub mod mesh;

pub use body::{Body, SurfaceHit};
pub use bvh::{MeshBvh, TriangleHit};
pub use mesh::{MassProperties, MeshReport, TriMesh};
