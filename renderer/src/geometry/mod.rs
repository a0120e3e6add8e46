//! Geometry: triangle meshes and their mass properties, the BVHs, analytic bodies, and the
//! generic mesh algorithms the rest of the project builds on (closest points, convex hull,
//! eigen-decomposition, subdivision, shape measures), plus the procedural analog bodies
//! (`body.analog`) and the seeded surface detail they are made with.

pub mod analogs;
pub mod body;
pub mod bvh;
pub mod closest;
pub mod detail;
pub mod eigen;
pub mod horizon;
pub mod hull;
pub mod measures;
pub mod mesh;
pub mod noise;
pub mod subdivide;

pub use body::{Body, SurfaceHit};
pub use bvh::{MeshBvh, TriangleHit, packet, wide};
pub use closest::ClosestPoint;
pub use eigen::symmetric_eigen;
pub use horizon::{HorizonMap, HorizonRegion};
pub use mesh::{MassProperties, MeshReport, TriMesh};
pub use packet::{LANES, RayPacket, SimdLevel, TraceMode};
pub use subdivide::{refine, subdivide};
