//! The unidirectional path tracer.
//!
//! Each camera sample integrates the pixel's area (box filter). At every surface vertex the
//! Sun is sampled directly (next-event estimation toward a delta direction, or a uniformly
//! sampled cone for a finite solar disc), then the BRDF is sampled for the next bounce, with
//! Russian roulette after the third vertex. `max_bounces` counts the vertices that receive
//! sunlight: 1 is direct sunlight only. Rays that leave the body see black space, so BRDF
//! sampling never finds the Sun and no multiple-importance weighting is needed.
//!
//! With `render.indirect_fraction = q < 1`, only a share `q` of a pixel's camera samples go on
//! past their first vertex, weighted `1/q` (splitting the estimate: direct sunlight from all
//! samples, interreflection from a few; unbiased). Which ones is fixed per pixel by a uniform
//! phase `φ`: sample `s` goes on when `⌊q(s + 1) + φ⌋ > ⌊qs + φ⌋`, so each sample goes on with
//! probability `q` and `n` samples send `⌊qn⌋` or `⌈qn⌉` paths on. The `j`-th path that goes on
//! draws its later dimensions as sample `j`, so those paths form a stratified prefix of their
//! own.
//!
//! Work is split into tiles run in parallel with rayon; every sample is a pure function of
//! (seed, pixel, sample index, dimension), so the image is the same bit for bit whatever the
//! number of threads.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use glam::Vec3A;
use rayon::prelude::*;

use crate::adaptive::{self, PixelEstimate, SamplingReport};
use crate::camera::Lens;
use crate::geometry::body::NO_FACE;
use crate::geometry::bvh::to_f32;
use crate::geometry::packet::{LANES, RayPacket, SimdLevel, TraceMode, trace_mode};
use crate::geometry::{HorizonMap, SurfaceHit, TriMesh};
use crate::indirect_filter::{self, SurfacePoint};
use crate::sampling::{Frame, PixelSampler, uniform_cone};
use crate::world::World;

/// Side of a square tile, pixels.
pub const TILE: u32 = 32;

/// The integrator's outputs: the radiance image and optional auxiliary layers.
#[derive(Clone, Debug, Default)]
pub struct RadianceImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Mean radiance over each pixel's area, row-major, W/(m²·sr).
    pub radiance: Vec<f32>,
    /// Distance to the first hit through the pixel centre (infinite on background).
    pub depth: Option<Vec<f32>>,
    /// World shading normal at the pixel centre's first hit (zero on background).
    pub normals: Option<Vec<[f32; 3]>>,
    /// Fraction of the pixel's samples whose camera ray hit the body.
    pub mask: Option<Vec<f32>>,
    /// Ray counts.
    pub stats: RayStats,
    /// Samples spent and the image's estimated error.
    pub sampling: SamplingReport,
}

/// How many rays of each kind were traced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Camera rays.
    pub camera: u64,
    /// Camera rays that hit the body.
    pub camera_hits: u64,
    /// Shadow rays toward the Sun.
    pub shadow: u64,
    /// Bounce rays.
    pub bounce: u64,
}

impl RayStats {
    /// All rays traced.
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.bounce
    }
}

/// Which auxiliary layers to produce.
#[derive(Clone, Copy, Debug, Default)]
pub struct Layers {
    /// Depth layer.
    pub depth: bool,
    /// Normal layer.
    pub normals: bool,
    /// Coverage mask layer.
    pub mask: bool,
}

/// Renders the world with at most `spp` samples per pixel: all of them without
/// `render.target` or `render.centroid_target_px`, else as many as [`crate::adaptive`] decides. `on_tile` is called after each
/// tile of each pass with the tile's pixel count (for progress bars: the total is
/// `width · height ·` [`pass_count`]).
pub fn render(
    world: &World,
    spp: u32,
    layers: Layers,
    on_tile: &(dyn Fn(u64) + Sync),
) -> RadianceImage {
    render_cancellable(world, spp, layers, on_tile, &AtomicBool::new(false))
        .expect("a render that nothing cancels completes")
}

/// [`render`], stopped early when `cancel` becomes true: every tile checks it before it
/// starts and before each of its rows, so a render stops within one tile row's samples per
/// thread and gives `None`. A render
/// that is not cancelled is the same image as [`render`]'s.
pub fn render_cancellable(
    world: &World,
    spp: u32,
    layers: Layers,
    on_tile: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Option<RadianceImage> {
    let (w, h) = (world.camera.width, world.camera.height);
    let mut goals = adaptive::Goals {
        relative_error: world.spec.render.target,
        centroid_px: world.spec.render.centroid_target_px,
        floor: 0.0,
    };
    let passes = adaptive::pass_sizes(spp, world.spec.render.is_adaptive());
    let counters = Counters::default();
    // Made here (its faces are probed as paths first bounce from them), before the tiles run.
    world.horizon();
    let mut tiles: Vec<Tile> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .map(|(x0, y0)| Tile::new(world, x0, y0))
        .collect();
    let pixels_skipped: u64 = tiles
        .iter()
        .filter(|t| !t.sees_body)
        .map(|t| t.pixels.len() as u64)
        .sum();

    let n = (w * h) as usize;
    let mut refine = vec![true; n];
    let mut centroid_plan: Option<adaptive::CentroidPlan> = None;
    let mut pixels = vec![PixelEstimate::default(); n];
    for (pass, &count) in passes.iter().enumerate() {
        tiles.par_iter_mut().for_each(|tile| {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            if tile.sees_body {
                tile.render_pass(world, count, &refine, &counters, cancel);
            }
            on_tile(tile.pixels.len() as u64);
        });
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        gather(&tiles, w, &mut pixels);
        if pass == 0 {
            goals.floor = adaptive::FLOOR_FRACTION * adaptive::reference_radiance(&pixels);
            centroid_plan = goals
                .centroid_px
                .map(|t| adaptive::CentroidPlan::new(&pixels, w as usize, t));
        }
        if pass + 1 < passes.len() {
            let counts = centroid_plan
                .as_ref()
                .map(|plan| plan.counts(&pixels, w as usize, spp));
            refine =
                adaptive::pixels_to_refine(&pixels, w as usize, spp, &goals, counts.as_deref());
        }
    }

    if world.spec.render.indirect_filter_px > 0 {
        filter_indirect(world, &mut pixels);
    }
    let mut image = RadianceImage {
        width: w,
        height: h,
        radiance: pixels.iter().map(|p| p.mean() as f32).collect(),
        depth: layers.depth.then(|| vec![f32::INFINITY; n]),
        normals: layers.normals.then(|| vec![[0.0; 3]; n]),
        mask: layers.mask.then(|| {
            pixels
                .iter()
                .map(|p| p.hits as f32 / p.n.max(1) as f32)
                .collect()
        }),
        stats: counters.snapshot(),
        sampling: SamplingReport::summarise(
            &pixels,
            w as usize,
            spp,
            &goals,
            passes.len() as u32,
            pixels_skipped,
        ),
    };
    if layers.depth || layers.normals {
        centre_layers(world, &mut image);
    }
    Some(image)
}

/// The passes a render of `world` at `spp` samples per pixel makes (1 without a target).
pub fn pass_count(world: &World, spp: u32) -> u64 {
    adaptive::pass_sizes(spp, world.spec.render.is_adaptive()).len() as u64
}

/// Copies every tile's pixel estimates into the image-wide array.
fn gather(tiles: &[Tile], width: u32, pixels: &mut [PixelEstimate]) {
    for t in tiles {
        for j in 0..t.h {
            let src = (j * t.w) as usize..((j + 1) * t.w) as usize;
            let start = ((t.y0 + j) * width + t.x0) as usize;
            pixels[start..start + t.w as usize].copy_from_slice(&t.pixels[src]);
        }
    }
}

/// Replaces every pixel's interreflection estimate by its filtered one
/// ([`crate::indirect_filter`]), guided by the pixel-centre rays' hits.
fn filter_indirect(world: &World, pixels: &mut [PixelEstimate]) {
    let w = world.camera.width as usize;
    let inv_f = (1.0 / world.camera.f_px) as f32;
    // Only pixels that some sample saw the body through can have a centre hit worth using.
    let seen: Vec<bool> = pixels.iter().map(|p| p.hits > 0).collect();
    let surface: Vec<Option<SurfacePoint>> = centre_hits(world, &seen)
        .into_iter()
        .map(|hit| {
            hit.map(|hit| SurfacePoint {
                position: hit.position,
                normal: hit.geometric_normal,
                footprint: hit.t * inv_f,
            })
        })
        .collect();
    let mean: Vec<f64> = pixels.iter().map(PixelEstimate::indirect_mean).collect();
    let filtered = indirect_filter::filter(
        &mean,
        &surface,
        w,
        world.spec.render.indirect_filter_px as usize,
    );
    for (p, m) in pixels.iter_mut().zip(filtered) {
        p.replace_indirect(m);
    }
}

/// The first hit through the centre of each pixel `k` of the image with `wanted[k]`, if any.
fn centre_hits(world: &World, wanted: &[bool]) -> Vec<Option<SurfaceHit>> {
    let cam = &world.camera;
    let origin = to_f32(cam.position);
    let w = cam.width as usize;
    (0..wanted.len())
        .into_par_iter()
        .map(|k| {
            if !wanted[k] {
                return None;
            }
            let (col, row) = ((k % w) as f64, (k / w) as f64);
            let dir = to_f32(cam.ray_direction(col + 0.5, row + 0.5));
            world.body.intersect(origin, dir, 0.0, f32::INFINITY)
        })
        .collect()
}

/// Depth and normal layers: the first hit through each pixel's centre.
fn centre_layers(world: &World, image: &mut RadianceImage) {
    let every_pixel = vec![true; image.radiance.len()];
    for (k, hit) in centre_hits(world, &every_pixel).into_iter().enumerate() {
        let Some(hit) = hit else { continue };
        if let Some(depth) = &mut image.depth {
            depth[k] = hit.t;
        }
        if let Some(normals) = &mut image.normals {
            normals[k] = hit.shading_normal.to_array();
        }
    }
}

#[derive(Default)]
struct Counters {
    camera: AtomicU64,
    camera_hits: AtomicU64,
    shadow: AtomicU64,
    bounce: AtomicU64,
}

impl Counters {
    fn add(&self, s: &RayStats) {
        self.camera.fetch_add(s.camera, Ordering::Relaxed);
        self.camera_hits.fetch_add(s.camera_hits, Ordering::Relaxed);
        self.shadow.fetch_add(s.shadow, Ordering::Relaxed);
        self.bounce.fetch_add(s.bounce, Ordering::Relaxed);
    }

    fn snapshot(&self) -> RayStats {
        RayStats {
            camera: self.camera.load(Ordering::Relaxed),
            camera_hits: self.camera_hits.load(Ordering::Relaxed),
            shadow: self.shadow.load(Ordering::Relaxed),
            bounce: self.bounce.load(Ordering::Relaxed),
        }
    }
}

/// Dimension pairs: 0 = pixel position; then per vertex k: 1 + 2k = Sun disc, 2 + 2k = BRDF.
const DIM_PIXEL: u32 = 0;

/// The one-dimensional stream of a pixel's phase `φ` for `render.indirect_fraction` (the
/// roulette's streams are the vertex numbers, far below it).
const DIM_INDIRECT_PHASE: u32 = 0xffff;

/// A square of the image and the running sums of its pixels, kept across passes.
struct Tile {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    /// Whether any camera ray through the tile can reach the body's bounding sphere.
    sees_body: bool,
    pixels: Vec<PixelEstimate>,
    batch: Vec<CameraSample>,
    traced: Vec<SampleRadiance>,
}

impl Tile {
    fn new(world: &World, x0: u32, y0: u32) -> Tile {
        let cam = &world.camera;
        let w = TILE.min(cam.width - x0);
        let h = TILE.min(cam.height - y0);
        Tile {
            x0,
            y0,
            w,
            h,
            sees_body: frustum_meets_sphere(
                world,
                [x0 as f64, y0 as f64, (x0 + w) as f64, (y0 + h) as f64],
            ),
            pixels: vec![PixelEstimate::default(); (w * h) as usize],
            batch: Vec::new(),
            traced: Vec::new(),
        }
    }

    /// Draws `count` more samples in every pixel of the tile that `refine` (flags over the whole
    /// image) selects, continuing each pixel's sequence where its previous pass stopped; stops
    /// at the next row once `cancel` is set.
    fn render_pass(
        &mut self,
        world: &World,
        count: u32,
        refine: &[bool],
        counters: &Counters,
        cancel: &AtomicBool,
    ) {
        let cam = &world.camera;
        let image_width = cam.width;
        let tracer = Tracer::new(world);
        let rays = CameraRays::new(world);
        let mut stats = RayStats::default();
        for j in 0..self.h {
            if cancel.load(Ordering::Relaxed) {
                break;
            }
            // One row of the tile at a time, all its samples in one batch (coherent rays, in order).
            self.batch.clear();
            let row = self.y0 + j;
            let selected = |i: u32| refine[(row * image_width + self.x0 + i) as usize];
            for i in (0..self.w).filter(|&i| selected(i)) {
                let col = self.x0 + i;
                let sampler = PixelSampler::new(world.spec.seed, col, row);
                let first = self.pixels[(j * self.w + i) as usize].n;
                for s in first..first + count {
                    let dir = rays.direction(col, row, sampler.get_2d(s, DIM_PIXEL));
                    self.batch.push(CameraSample {
                        dir,
                        sampler,
                        index: s,
                    });
                }
            }
            if self.batch.is_empty() {
                continue;
            }
            self.traced.clear();
            self.traced
                .resize(self.batch.len(), SampleRadiance::default());
            tracer.trace_batch(&self.batch, &mut self.traced, &mut stats);
            let mut results = self.traced.chunks_exact(count as usize);
            for i in (0..self.w).filter(|&i| selected(i)) {
                let pixel = &mut self.pixels[(j * self.w + i) as usize];
                for r in results.next().expect("one chunk per selected pixel") {
                    pixel.add(r.radiance, r.hit);
                    pixel.add_indirect(r.indirect);
                }
            }
        }
        counters.add(&stats);
    }
}

/// The camera's ray directions in single precision: `normalize(x·du/f + y·dv/f + z)` with
/// `du = col − c_x + p_x` (the integer part taken in double precision, so that wide images keep
/// the sample's sub-pixel position). Its error, ~1e-7 rad, is a thousandth of a 1024-px 10°
/// pixel; the double-precision [`crate::camera::Camera::ray_direction`] cost a tenth of a
/// direct-light render (its division and square root).
#[derive(Clone, Copy, Debug)]
pub struct CameraRays {
    x: Vec3A,
    y: Vec3A,
    z: Vec3A,
    inv_f: f32,
    principal_point: [f64; 2],
    /// A lens's intrinsics and distortion: then each sample's direction is solved for in
    /// double precision through the inverse model.
    lens: Option<Lens>,
}

impl CameraRays {
    /// The generator of `world`'s camera.
    pub fn new(world: &World) -> Self {
        let cam = &world.camera;
        CameraRays {
            x: to_f32(cam.x),
            y: to_f32(cam.y),
            z: to_f32(cam.z),
            inv_f: (1.0 / cam.f_px) as f32,
            principal_point: cam.principal_point,
            lens: cam.lens,
        }
    }

    /// The unit direction through point `p ∈ [0, 1)²` of pixel (`col`, `row`).
    #[inline]
    pub fn direction(&self, col: u32, row: u32, p: glam::Vec2) -> Vec3A {
        if let Some(lens) = &self.lens {
            let u = f64::from(col) + f64::from(p.x);
            let v = f64::from(row) + f64::from(p.y);
            let [x, y] = lens.distortion.newton(lens.pixel_to_distorted([u, v])).0;
            return (self.x * x as f32 + self.y * y as f32 + self.z).normalize();
        }
        let du = (col as f64 - self.principal_point[0]) as f32 + p.x;
        let dv = (row as f64 - self.principal_point[1]) as f32 + p.y;
        (self.x * (du * self.inv_f) + self.y * (dv * self.inv_f) + self.z).normalize()
    }
}

/// Whether any ray from the camera through the image rectangle `[u0, v0, u1, v1]` (pixels) can
/// meet the body's bounding sphere: false when the sphere lies wholly outside one of the four
/// side planes of the rectangle's frustum. (A pinhole's rays through a rectangle fill exactly
/// that frustum, so no tile that could see the body is skipped.)
fn frustum_meets_sphere(world: &World, [u0, v0, u1, v1]: [f64; 4]) -> bool {
    let cam = &world.camera;
    let centre = world.body.center_of_mass - cam.position;
    // A margin for the f32 tracing and the tessellation's own rounding.
    let radius = world.body.bounding_radius * (1.0 + 1e-6) + 1e-9 * centre.length();
    let (corners, middle) = match &cam.lens {
        None => (
            [
                cam.ray_direction(u0, v0),
                cam.ray_direction(u1, v0),
                cam.ray_direction(u1, v1),
                cam.ray_direction(u0, v1),
            ],
            cam.ray_direction(0.5 * (u0 + u1), 0.5 * (v0 + v1)),
        ),
        Some(lens) => {
            // Distortion curves the rectangle's edges: take the pinhole frustum of the box
            // that bounds the undistorted points of its boundary (every pixel corner on it),
            // widened by a pixel.
            let [x0, y0, x1, y1] = undistorted_bounds(cam, [u0, v0, u1, v1]);
            let margin = 1.0 / lens.fx.min(lens.fy);
            let (x0, y0, x1, y1) = (x0 - margin, y0 - margin, x1 + margin, y1 + margin);
            (
                [
                    cam.direction_of_normalised(x0, y0),
                    cam.direction_of_normalised(x1, y0),
                    cam.direction_of_normalised(x1, y1),
                    cam.direction_of_normalised(x0, y1),
                ],
                cam.direction_of_normalised(0.5 * (x0 + x1), 0.5 * (y0 + y1)),
            )
        }
    };
    (0..4).all(|k| {
        let normal = corners[k].cross(corners[(k + 1) % 4]).normalize();
        let inward = if normal.dot(middle) < 0.0 {
            -normal
        } else {
            normal
        };
        inward.dot(centre) >= -radius
    })
}

/// The box `[x0, y0, x1, y1]` in undistorted normalised coordinates that holds the inverse
/// images of the pixel corners on the boundary of the image rectangle `[u0, v0, u1, v1]`.
fn undistorted_bounds(cam: &crate::camera::Camera, [u0, v0, u1, v1]: [f64; 4]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut add = |u: f64, v: f64| {
        let [x, y] = cam.normalised_point(u, v);
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    };
    let (nu, nv) = ((u1 - u0).ceil() as u32, (v1 - v0).ceil() as u32);
    for i in 0..=nu {
        let u = (u0 + f64::from(i)).min(u1);
        add(u, v0);
        add(u, v1);
    }
    for j in 0..=nv {
        let v = (v0 + f64::from(j)).min(v1);
        add(u0, v);
        add(u1, v);
    }
    b
}

/// One camera sample to trace: its direction from the camera, and the sampler and sample index
/// its later dimensions (Sun disc, BRDF, roulette) draw from.
#[derive(Clone, Copy, Debug)]
struct CameraSample {
    dir: Vec3A,
    sampler: PixelSampler,
    index: u32,
}

/// What one camera sample brought back.
#[derive(Clone, Copy, Debug, Default)]
struct SampleRadiance {
    /// Radiance along the camera ray.
    radiance: f32,
    /// The part of it that arrived by interreflection (lit vertices after the first).
    indirect: f32,
    /// Whether the camera ray hit the body.
    hit: bool,
}

/// The share of first-bounce directions drawn from a face's horizon region where it has one
/// ([`Tracer::sample_bounce`]). Measured on Bennu at 3 bounces, 64 spp (error² × time, lower
/// is better, against BRDF sampling alone): 0.15 → 0.54, 0.25 → 0.55, 0.5 → 0.61; 0.25 also
/// spent the fewest samples under adaptive sampling.
const HORIZON_PROBABILITY: f32 = 0.25;

/// A path's running state between vertices.
#[derive(Clone, Copy, Debug)]
struct Path {
    origin: Vec3A,
    dir: Vec3A,
    throughput: f32,
    radiance: f32,
    /// The part of `radiance` gathered after the first vertex.
    indirect: f32,
}

/// A surface vertex once its Sun direction and BRDF value are known, before its shadow ray
/// is answered.
#[derive(Clone, Copy, Debug)]
struct Vertex {
    frame: Frame,
    /// The mesh face ([`NO_FACE`] on analytic shapes).
    face: u32,
    wo: Vec3A,
    ng: Vec3A,
    offset_origin: Vec3A,
    /// Toward the Sun, the BRDF value and `cos θᵢ` (shading frame), when the Sun is above
    /// the geometric horizon and the BRDF is not zero there.
    sun: Option<(Vec3A, f32, f32)>,
}

/// Per-thread tracing state.
struct Tracer<'a> {
    world: &'a World,
    origin: Vec3A,
    sun: Vec3A,
    sun_frame: Frame,
    irradiance: f32,
    one_minus_cos_sun: f32,
    max_vertices: u32,
    /// `render.indirect_fraction`: the share of samples whose paths go on past vertex 0.
    indirect_fraction: f64,
    convex: bool,
    epsilon: f32,
    /// Where bounce rays can meet the body, for the horizon sampling strategy.
    horizon: Option<(&'a HorizonMap, &'a TriMesh)>,
    /// Single rays, or packets with which kernels, for [`Tracer::trace_batch`].
    mode: TraceMode,
}

impl<'a> Tracer<'a> {
    fn new(world: &'a World) -> Self {
        Self::with_mode(world, trace_mode())
    }

    fn with_mode(world: &'a World, mode: TraceMode) -> Self {
        let sun = world.sun_direction_f32();
        Tracer {
            world,
            origin: to_f32(world.camera.position),
            sun,
            sun_frame: Frame::new(sun),
            irradiance: world.sun.irradiance as f32,
            one_minus_cos_sun: (1.0 - world.sun.cos_angular_radius) as f32,
            max_vertices: world.spec.render.max_bounces,
            indirect_fraction: world.spec.render.indirect_fraction,
            convex: world.body.is_convex(),
            epsilon: world.body.ray_epsilon,
            horizon: world.horizon(),
            mode,
        }
    }

    /// A direction toward the Sun for path vertex `vertex` of sample `s`: the centre for a
    /// delta light (no sample is drawn: it would be ignored), else uniform in its cone.
    #[inline]
    fn sun_direction(&self, sampler: &PixelSampler, s: u32, vertex: u32) -> Vec3A {
        if self.one_minus_cos_sun == 0.0 {
            return self.sun;
        }
        let u = sampler.get_2d(s, 1 + 2 * vertex);
        self.sun_frame
            .to_world(uniform_cone(u, self.one_minus_cos_sun))
    }

    /// Traces every sample of `samples` into the same slot of `out`: the same values, bit for
    /// bit, and the same ray counts as [`Tracer::trace`] on each in turn. In packet mode the
    /// camera rays go 8 at a time as a packet, then the Sun shadow rays of their hits as one
    /// packet (lanes that need none inactive); bounce rays, which scatter, and their shadow
    /// rays go one at a time through the wide tree (measured faster than packets for them:
    /// README, "Speed").
    fn trace_batch(
        &self,
        samples: &[CameraSample],
        out: &mut [SampleRadiance],
        stats: &mut RayStats,
    ) {
        match self.mode {
            TraceMode::Packets(level) if self.max_vertices > 0 => {
                for (chunk, slots) in samples.chunks(LANES).zip(out.chunks_mut(LANES)) {
                    self.trace_packet(level, chunk, slots, stats);
                }
            }
            _ => {
                for (sample, slot) in samples.iter().zip(out.iter_mut()) {
                    *slot = self.trace(sample.dir, &sample.sampler, sample.index, stats);
                }
            }
        }
    }

    /// Up to [`LANES`] camera samples (see [`Tracer::trace_batch`]): the camera rays as one
    /// packet and their shadow rays as another, then each path on one ray at a time.
    fn trace_packet(
        &self,
        level: SimdLevel,
        samples: &[CameraSample],
        out: &mut [SampleRadiance],
        stats: &mut RayStats,
    ) {
        let body = &self.world.body;
        let mut paths = [Path {
            origin: self.origin,
            dir: Vec3A::Z,
            throughput: 1.0,
            radiance: 0.0,
            indirect: 0.0,
        }; LANES];
        for (lane, sample) in samples.iter().enumerate() {
            paths[lane].dir = sample.dir;
            out[lane] = SampleRadiance::default();
        }
        stats.camera += samples.len() as u64;
        let mut rays = RayPacket::new();
        for (lane, path) in paths.iter().enumerate().take(samples.len()) {
            rays.set(lane, path.origin, path.dir, 0.0, f32::INFINITY);
        }
        let hits = body.intersect_packet(level, &rays);
        let mut vertices: [Option<Vertex>; LANES] = [None; LANES];
        let mut shadow = RayPacket::new();
        for (lane, sample) in samples.iter().enumerate() {
            let Some(hit) = &hits[lane] else {
                continue;
            };
            stats.camera_hits += 1;
            out[lane].hit = true;
            let Some(v) = self.vertex(hit, paths[lane].dir, &sample.sampler, sample.index, 0)
            else {
                continue;
            };
            if let Some(to_sun) = self.shadow_ray(&v) {
                stats.shadow += 1;
                shadow.set(lane, v.offset_origin, to_sun, 0.0, f32::INFINITY);
            }
            vertices[lane] = Some(v);
        }
        let open = if shadow.active() != 0 {
            body.unoccluded_packet(level, &shadow)
        } else {
            0
        };
        for (lane, sample) in samples.iter().enumerate() {
            let Some(v) = &vertices[lane] else {
                continue;
            };
            let lit = shadow.active() >> lane & 1 == 0 || open >> lane & 1 == 1;
            let path = &mut paths[lane];
            if let Some(s) =
                self.finish_vertex(path, v, lit, &sample.sampler, sample.index, 0, stats)
            {
                self.walk(path, 1, &sample.sampler, s, stats);
            }
        }
        for (lane, slot) in out.iter_mut().enumerate().take(samples.len()) {
            slot.radiance = paths[lane].radiance;
            slot.indirect = paths[lane].indirect;
        }
    }

    /// Radiance arriving at the camera along `dir`: in all and by interreflection; also
    /// whether the camera ray hit the body.
    #[inline]
    fn trace(
        &self,
        dir: Vec3A,
        sampler: &PixelSampler,
        s: u32,
        stats: &mut RayStats,
    ) -> SampleRadiance {
        stats.camera += 1;
        let mut path = Path {
            origin: self.origin,
            dir,
            throughput: 1.0,
            radiance: 0.0,
            indirect: 0.0,
        };
        let hit = self.walk(&mut path, 0, sampler, s, stats);
        SampleRadiance {
            radiance: path.radiance,
            indirect: path.indirect,
            hit,
        }
    }

    /// Follows `path` one ray at a time from vertex `first` on; returns whether the first
    /// ray hit the body.
    #[inline]
    fn walk(
        &self,
        path: &mut Path,
        first: u32,
        sampler: &PixelSampler,
        s: u32,
        stats: &mut RayStats,
    ) -> bool {
        let body = &self.world.body;
        let mut hit_first = false;
        let mut s = s;
        for vertex in first..self.max_vertices {
            let Some(hit) = body.intersect(path.origin, path.dir, 0.0, f32::INFINITY) else {
                break;
            };
            if vertex == 0 {
                stats.camera_hits += 1;
            }
            if vertex == first {
                hit_first = true;
            }
            let Some(v) = self.vertex(&hit, path.dir, sampler, s, vertex) else {
                break;
            };
            let lit = match self.shadow_ray(&v) {
                None => true,
                Some(to_sun) => {
                    stats.shadow += 1;
                    body.unoccluded(v.offset_origin, to_sun, 0.0, f32::INFINITY)
                }
            };
            match self.finish_vertex(path, &v, lit, sampler, s, vertex, stats) {
                Some(next) => s = next,
                None => break,
            }
        }
        hit_first
    }

    /// The vertex at `hit`, reached along `dir`: its frame, offset origin and Sun term; `None`
    /// when the ray met the inside of the closed body (nothing reaches it).
    #[inline]
    fn vertex(
        &self,
        hit: &SurfaceHit,
        dir: Vec3A,
        sampler: &PixelSampler,
        s: u32,
        vertex: u32,
    ) -> Option<Vertex> {
        let ng = hit.geometric_normal;
        if ng.dot(dir) >= 0.0 {
            return None;
        }
        let frame = Frame::new(hit.shading_normal);
        let wo = frame.to_local(-dir);
        let offset_origin = hit.position + self.epsilon * ng;
        let to_sun = self.sun_direction(sampler, s, vertex);
        let mut sun = None;
        if ng.dot(to_sun) > 0.0 {
            let wi = frame.to_local(to_sun);
            // Zero below either horizon of the shading frame: no shadow ray is wasted there.
            let f = self.world.brdf.eval(wo, wi);
            if f > 0.0 {
                sun = Some((to_sun, f, wi.z));
            }
        }
        Some(Vertex {
            frame,
            face: hit.face,
            wo,
            ng,
            offset_origin,
            sun,
        })
    }

    /// The bounce direction (world) and its Monte Carlo weight `f_r·cos θᵢ / p(ωᵢ)` from `u`.
    ///
    /// At the first vertex, on a face with a horizon region, the direction comes from the
    /// region with probability [`HORIZON_PROBABILITY`], else from the BRDF, and is weighted by
    /// the mixture density `p = q·p_h + (1 − q)·p_f` (one-sample multiple importance sampling,
    /// balance heuristic): unbiased whichever strategy drew it, as `p_f > 0` wherever
    /// `f_r > 0`. Elsewhere it is the BRDF's own sample: at later vertices the paths that the
    /// region finds cost more than their share of the noise (measured, README "Speed").
    #[inline]
    fn sample_bounce(&self, v: &Vertex, u: glam::Vec2, vertex: u32) -> Option<(Vec3A, f32)> {
        let brdf = &self.world.brdf;
        let region = match self.horizon {
            Some((map, mesh)) if v.face != NO_FACE && vertex == 0 => {
                map.region(&self.world.body, mesh, v.face)
            }
            _ => None,
        };
        let Some(region) = region else {
            let b = brdf.sample(v.wo, u)?;
            return Some((v.frame.to_world(b.wi), b.weight));
        };
        let q = HORIZON_PROBABILITY;
        let geometric = Frame::new(v.ng);
        let (world_dir, wi, value, brdf_pdf, horizon_pdf) = if u.x < q {
            let local = region.sample(glam::Vec2::new(u.x / q, u.y));
            let world_dir = geometric.to_world(local);
            let wi = v.frame.to_local(world_dir);
            if wi.z <= 0.0 {
                return None;
            }
            let (value, brdf_pdf) = brdf.eval_pdf(v.wo, wi);
            (world_dir, wi, value, brdf_pdf, region.pdf(local))
        } else {
            let b = brdf.sample(v.wo, glam::Vec2::new((u.x - q) / (1.0 - q), u.y))?;
            let world_dir = v.frame.to_world(b.wi);
            let pdf = region.pdf(geometric.to_local(world_dir));
            (world_dir, b.wi, b.value, b.pdf, pdf)
        };
        let density = q * horizon_pdf + (1.0 - q) * brdf_pdf;
        (density > 0.0 && value > 0.0).then(|| (world_dir, value * wi.z / density))
    }

    /// The direction of the shadow ray the vertex needs, if any (a convex body never shadows
    /// itself).
    #[inline]
    fn shadow_ray(&self, v: &Vertex) -> Option<Vec3A> {
        v.sun.filter(|_| !self.convex).map(|(to_sun, _, _)| to_sun)
    }

    /// Adds the vertex's sunlight when `lit`, then samples the bounce. When the path goes on
    /// (its origin and direction set to the bounce ray's), returns the sample index its later
    /// dimensions draw from: `s`, or at vertex 0 with an indirect fraction below 1 the path's
    /// rank among the pixel's paths that go on (module docs).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn finish_vertex(
        &self,
        path: &mut Path,
        v: &Vertex,
        lit: bool,
        sampler: &PixelSampler,
        s: u32,
        vertex: u32,
        stats: &mut RayStats,
    ) -> Option<u32> {
        if let Some((_, f, cos_i)) = v.sun
            && lit
        {
            let light = path.throughput * f * cos_i * self.irradiance;
            path.radiance += light;
            if vertex > 0 {
                path.indirect += light;
            }
        }
        // A convex body never lights itself; stop when no further vertex is wanted.
        if self.convex || vertex + 1 == self.max_vertices {
            return None;
        }
        let mut s = s;
        if vertex == 0 && self.indirect_fraction < 1.0 {
            s = self.rank_among_continuing(sampler, s)?;
        }
        let (next, weight) = self.sample_bounce(v, sampler.get_2d(s, 2 + 2 * vertex), vertex)?;
        if v.ng.dot(next) <= 0.0 {
            return None;
        }
        path.throughput *= weight;
        if vertex == 0 && self.indirect_fraction < 1.0 {
            path.throughput /= self.indirect_fraction as f32;
        }
        if vertex >= 2 {
            let survive = path.throughput.min(0.95);
            if sampler.get_1d(s, vertex) >= survive {
                return None;
            }
            path.throughput /= survive;
        }
        if path.throughput.is_nan() || path.throughput <= 0.0 {
            return None;
        }
        stats.bounce += 1;
        path.origin = v.offset_origin;
        path.dir = next.normalize();
        Some(s)
    }

    /// Whether sample `s` of the pixel goes on past its first vertex under the indirect
    /// fraction `q`, and if so its rank `j` among the pixel's samples that do (module docs):
    /// with the pixel's phase `φ`, `s` goes on when `⌊q(s + 1) + φ⌋ > ⌊qs + φ⌋`, and
    /// `j = ⌊qs + φ⌋`.
    #[inline]
    fn rank_among_continuing(&self, sampler: &PixelSampler, s: u32) -> Option<u32> {
        let q = self.indirect_fraction;
        let phase = sampler.get_1d(0, DIM_INDIRECT_PHASE) as f64;
        let before = (q * s as f64 + phase).floor();
        let after = (q * (s as f64 + 1.0) + phase).floor();
        (after > before).then_some(before as u32)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::brdf::BrdfSpec;
    use crate::geometry::TriMesh;
    use crate::scene::{CameraSpec, SceneSpec, ShapeSpec, SunSpec};

    /// Every camera sample of the image in the integrator's order (rows of 32-pixel tiles,
    /// a pixel's samples together), cut into the tile-row batches a plain (single-pass) render makes.
    fn batches(world: &World, spp: u32) -> Vec<Vec<CameraSample>> {
        let cam = &world.camera;
        let rays = CameraRays::new(world);
        let mut out = Vec::new();
        for y0 in (0..cam.height).step_by(TILE as usize) {
            for x0 in (0..cam.width).step_by(TILE as usize) {
                for row in y0..(y0 + TILE).min(cam.height) {
                    let mut batch = Vec::new();
                    for col in x0..(x0 + TILE).min(cam.width) {
                        let sampler = PixelSampler::new(world.spec.seed, col, row);
                        for index in 0..spp {
                            let dir = rays.direction(col, row, sampler.get_2d(index, DIM_PIXEL));
                            batch.push(CameraSample {
                                dir,
                                sampler,
                                index,
                            });
                        }
                    }
                    out.push(batch);
                }
            }
        }
        out
    }

    /// Traces the whole image sample by sample and in batches in every packet mode: the
    /// radiance and hit of every sample, and the ray counts, must be identical.
    fn packets_match_single_rays(world: &World, spp: u32) -> RayStats {
        let batches = batches(world, spp);
        let single = Tracer::with_mode(world, TraceMode::SingleRay);
        let mut reference = Vec::new();
        let mut ref_stats = RayStats::default();
        for batch in &batches {
            for s in batch {
                let r = single.trace(s.dir, &s.sampler, s.index, &mut ref_stats);
                reference.push((r.radiance, r.indirect, r.hit));
            }
        }
        for level in SimdLevel::supported() {
            let tracer = Tracer::with_mode(world, TraceMode::Packets(level));
            let mut stats = RayStats::default();
            let mut k = 0;
            for batch in &batches {
                let mut out = vec![SampleRadiance::default(); batch.len()];
                tracer.trace_batch(batch, &mut out, &mut stats);
                for o in &out {
                    let (radiance, indirect, hit) = reference[k];
                    assert_eq!(
                        (o.radiance.to_bits(), o.indirect.to_bits(), o.hit),
                        (radiance.to_bits(), indirect.to_bits(), hit),
                        "{level:?}: sample {k}"
                    );
                    k += 1;
                }
            }
            assert_eq!(stats, ref_stats, "{level:?}");
        }
        ref_stats
    }

    #[test]
    fn packets_trace_what_single_rays_trace_on_a_concave_analog() {
        // Itokawa analog, principled BRDF, a finite solar disc, 4 vertices, smooth shading.
        let mut spec = SceneSpec::default()
            .with_seed(5)
            .with_camera(CameraSpec {
                resolution: [72, 40],
                ..CameraSpec::at(glam::DVec3::new(0.1, -3.6, 0.4))
            })
            .with_sun(SunSpec {
                angular_radius_deg: 0.27,
                ..SunSpec::phase_azimuth(55.0, 40.0)
            })
            .with_shape(ShapeSpec::Analog("itokawa".into()))
            .with_brdf(BrdfSpec::principled_dielectric(0.3, 0.4))
            // 6 samples per pixel: packets straddle pixels and batches end in partial packets.
            .with_sampling(6, 4);
        spec.body.smooth_normals = true;
        let world = World::new(spec).unwrap();
        let stats = packets_match_single_rays(&world, 6);
        assert!(stats.camera_hits > stats.camera / 4, "{stats:?}");
        assert!(stats.shadow > 0 && stats.bounce > 0, "{stats:?}");
    }

    #[test]
    fn packets_trace_what_single_rays_trace_on_a_real_shape() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/mithra.obj");
        let (mesh, _) = TriMesh::load_obj(&path).unwrap();
        let c = mesh.mass_properties().centroid;
        let r = mesh.max_distance_from(c);
        // Delta Sun at 60° phase, Lambert, 3 vertices; the body fills most of a 10° frame.
        let spec = SceneSpec::default()
            .with_seed(9)
            .with_camera(CameraSpec {
                resolution: [64, 64],
                ..CameraSpec::at(c + glam::DVec3::new(0.0, -r / 0.8 / 5f64.to_radians().tan(), 0.0))
            })
            .with_sun(SunSpec::phase_azimuth(60.0, 30.0))
            .with_shape(ShapeSpec::Mesh(path))
            .with_brdf(BrdfSpec::Lambert { albedo: 0.2 })
            .with_sampling(8, 3);
        let world = World::new(spec).unwrap();
        let stats = packets_match_single_rays(&world, 8);
        assert!(stats.camera_hits > stats.camera / 5, "{stats:?}");
        assert!(stats.shadow > 0 && stats.bounce > 0, "{stats:?}");
    }

    #[test]
    fn packets_trace_what_single_rays_trace_on_a_sphere() {
        let spec = SceneSpec::default()
            .with_seed(3)
            .with_camera(CameraSpec {
                resolution: [40, 40],
                ..CameraSpec::default()
            })
            .with_sun(SunSpec::phase_azimuth(30.0, 0.0))
            .with_shape(ShapeSpec::Sphere {
                radius: 1.0,
                center: glam::DVec3::ZERO,
            })
            .with_brdf(BrdfSpec::Lambert { albedo: 0.3 })
            .with_sampling(8, 1);
        let world = World::new(spec).unwrap();
        let stats = packets_match_single_rays(&world, 8);
        assert!(stats.camera_hits > 0 && stats.shadow == 0, "{stats:?}");
    }
}
