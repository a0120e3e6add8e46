//! The rendered body: a triangle mesh behind a BVH, or an analytic sphere or ellipsoid.

use std::time::Instant;

use glam::{DVec3, Vec3A};

use super::bvh::packet::{LANES, RayPacket, SimdLevel};
use super::bvh::{MeshBvh, TriangleHit, to_f32};
use super::mesh::TriMesh;

/// The geometry of a body, with what shading needs at a hit.
#[allow(clippy::large_enum_variant)] // one per body; boxing would only add an indirection
pub enum Shape {
    /// A closed triangle mesh.
    Mesh {
        /// The mesh (vertices in scene units).
        mesh: TriMesh,
        /// Its BVH.
        bvh: MeshBvh,
        /// Outward unit face normals, one per face.
        face_normals: Vec<Vec3A>,
        /// Vertex normals, when the scene asks for smooth shading.
        vertex_normals: Option<Vec<Vec3A>>,
    },
    /// An axis-aligned ellipsoid (a sphere when the radii are equal), intersected exactly.
    Ellipsoid {
        /// Centre.
        center: DVec3,
        /// Semi-axes along x, y, z.
        radii: DVec3,
    },
}

/// A surface point hit by a ray.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Distance along the ray.
    pub t: f32,
    /// World position.
    pub position: Vec3A,
    /// Outward geometric normal (of the face, or of the analytic surface).
    pub geometric_normal: Vec3A,
    /// Normal used for shading (equal to the geometric one unless smooth shading is on).
    pub shading_normal: Vec3A,
    /// The mesh face hit ([`NO_FACE`] on analytic shapes).
    pub face: u32,
}

/// [`SurfaceHit::face`] of a hit on an analytic shape.
pub const NO_FACE: u32 = u32::MAX;

/// Wall-clock seconds of the stages of [`Body::from_mesh_timed`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodySetupSeconds {
    /// Volume, centre of mass and bounding radius.
    pub mass_properties: f64,
    /// The BVH (binary and wide trees).
    pub bvh: f64,
}

/// A body ready to be traced: its shape, centre of mass and size.
pub struct Body {
    /// The geometry.
    pub shape: Shape,
    /// Centre of mass: the volume centroid (uniform density).
    pub center_of_mass: DVec3,
    /// Enclosed volume (signed for meshes: negative when wound inside out).
    pub volume: f64,
    /// Radius of the bounding sphere about the centre of mass.
    pub bounding_radius: f64,
    /// Offset applied along the geometric normal to secondary-ray origins.
    pub ray_epsilon: f32,
}

impl Body {
    /// A body from a mesh. `smooth` interpolates vertex normals for shading.
    pub fn from_mesh(mesh: TriMesh, smooth: bool) -> Body {
        Self::from_mesh_timed(mesh, smooth).0
    }

    /// [`Body::from_mesh`], with the seconds its stages took (wall clock).
    pub fn from_mesh_timed(mesh: TriMesh, smooth: bool) -> (Body, BodySetupSeconds) {
        let start = Instant::now();
        let props = mesh.mass_properties();
        let bounding_radius = mesh.max_distance_from(props.centroid);
        let mass_properties = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let bvh = MeshBvh::build(&mesh);
        let bvh_seconds = start.elapsed().as_secs_f64();
        let face_normals = (0..mesh.faces.len())
            .map(|i| to_f32(mesh.face_normal(i)))
            .collect();
        let vertex_normals =
            smooth.then(|| mesh.vertex_normals().into_iter().map(to_f32).collect());
        let extent = mesh
            .vertices
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs().max_element()));
        let body = Body {
            shape: Shape::Mesh {
                mesh,
                bvh,
                face_normals,
                vertex_normals,
            },
            center_of_mass: props.centroid,
            volume: props.volume,
            bounding_radius,
            // A hit point rebuilt from barycentrics is good to a few f32 ulps of the coordinates'
            // magnitude (~1e-7 relative): offset well above that, far below any surface detail.
            ray_epsilon: (extent * 1e-5).max(bounding_radius * 1e-6) as f32,
        };
        let seconds = BodySetupSeconds {
            mass_properties,
            bvh: bvh_seconds,
        };
        (body, seconds)
    }

    /// An analytic ellipsoid (a sphere when all radii are equal).
    pub fn ellipsoid(center: DVec3, radii: DVec3) -> Body {
        Body {
            shape: Shape::Ellipsoid { center, radii },
            center_of_mass: center,
            volume: 4.0 / 3.0 * std::f64::consts::PI * radii.x * radii.y * radii.z,
            bounding_radius: radii.max_element(),
            ray_epsilon: 0.0,
        }
    }

    /// True for shapes that cannot shadow or light themselves (analytic convex bodies).
    pub fn is_convex(&self) -> bool {
        matches!(self.shape, Shape::Ellipsoid { .. })
    }

    /// The first surface point along `origin + t·dir` (`dir` unit), `tmin < t < tmax`.
    #[inline]
    pub fn intersect(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> Option<SurfaceHit> {
        match &self.shape {
            Shape::Mesh { bvh, .. } => {
                let hit = bvh.closest_hit(origin, dir, tmin, tmax)?;
                Some(self.mesh_surface(&hit))
            }
            Shape::Ellipsoid { center, radii } => {
                let o = (origin.as_dvec3() - *center) / *radii;
                let d = dir.as_dvec3() / *radii;
                let a = d.length_squared();
                let b = o.dot(d);
                let c = o.length_squared() - 1.0;
                let disc = b * b - a * c;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                // Numerically stable roots.
                let q = -(b + b.signum() * sq);
                let (t0, t1) = {
                    let r0 = q / a;
                    let r1 = c / q;
                    if r0 < r1 { (r0, r1) } else { (r1, r0) }
                };
                let t = [t0, t1]
                    .into_iter()
                    .find(|&t| t > tmin as f64 && t < tmax as f64)?;
                let p_local = o + t * d;
                let n = (p_local / *radii).normalize();
                let nf = to_f32(n);
                Some(SurfaceHit {
                    t: t as f32,
                    position: to_f32(*center + p_local * *radii),
                    geometric_normal: nf,
                    shading_normal: nf,
                    face: NO_FACE,
                })
            }
        }
    }

    /// True when nothing of the body blocks `origin + t·dir`, `tmin < t < tmax`.
    #[inline]
    pub fn unoccluded(&self, origin: Vec3A, dir: Vec3A, tmin: f32, tmax: f32) -> bool {
        match &self.shape {
            Shape::Mesh { bvh, .. } => bvh.unoccluded(origin, dir, tmin, tmax),
            Shape::Ellipsoid { .. } => self.intersect(origin, dir, tmin, tmax).is_none(),
        }
    }

    /// The surface record of a mesh hit (geometric normal, interpolated shading normal).
    #[inline]
    fn mesh_surface(&self, hit: &TriangleHit) -> SurfaceHit {
        let Shape::Mesh {
            mesh,
            face_normals,
            vertex_normals,
            ..
        } = &self.shape
        else {
            unreachable!("mesh_surface is only called for mesh bodies")
        };
        let ng = face_normals[hit.face as usize];
        let shading_normal = match vertex_normals {
            None => ng,
            Some(vn) => {
                let f = mesh.faces[hit.face as usize];
                let n = (1.0 - hit.b1 - hit.b2) * vn[f[0] as usize]
                    + hit.b1 * vn[f[1] as usize]
                    + hit.b2 * vn[f[2] as usize];
                n.normalize_or(ng)
            }
        };
        SurfaceHit {
            t: hit.t,
            position: hit.position,
            geometric_normal: ng,
            shading_normal,
            face: hit.face,
        }
    }

    /// [`Body::intersect`] for each active lane of `packet` (`None` for misses and inactive
    /// lanes), the same values bit for bit; meshes are traced as one packet with the kernels
    /// of `level`, analytic shapes lane by lane.
    pub fn intersect_packet(
        &self,
        level: SimdLevel,
        packet: &RayPacket,
    ) -> [Option<SurfaceHit>; LANES] {
        match &self.shape {
            Shape::Mesh { bvh, .. } => bvh
                .closest_hit_packet_with(level, packet)
                .map(|h| h.map(|h| self.mesh_surface(&h))),
            Shape::Ellipsoid { .. } => std::array::from_fn(|l| {
                (packet.active() >> l & 1 == 1)
                    .then(|| {
                        let (o, d, tmin, tmax) = packet.ray(l);
                        self.intersect(o, d, tmin, tmax)
                    })
                    .flatten()
            }),
        }
    }

    /// Bit `l` set when lane `l` of `packet` is active and [`Body::unoccluded`] for its ray.
    pub fn unoccluded_packet(&self, level: SimdLevel, packet: &RayPacket) -> u32 {
        match &self.shape {
            Shape::Mesh { bvh, .. } => bvh.unoccluded_packet_with(level, packet),
            Shape::Ellipsoid { .. } => (0..LANES)
                .filter(|&l| packet.active() >> l & 1 == 1)
                .filter(|&l| {
                    let (o, d, tmin, tmax) = packet.ray(l);
                    self.unoccluded(o, d, tmin, tmax)
                })
                .fold(0, |m, l| m | 1 << l),
        }
    }

    /// Number of triangles (0 for analytic shapes).
    pub fn triangle_count(&self) -> usize {
        match &self.shape {
            Shape::Mesh { mesh, .. } => mesh.faces.len(),
            Shape::Ellipsoid { .. } => 0,
        }
    }
}
