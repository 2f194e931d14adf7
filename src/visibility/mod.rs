//! Ray queries against the scene's triangles: batched shadow-ray occlusion and closest hit.
//!
//! One trait, three implementations (every fast path has a slow twin that checks it):
//!
//! * [`embree`] — Debian's Embree 3 through `embree-sys` (only when built with it),
//! * [`bvh`] — a pure-Rust obvhs CWBVH, the fallback and the cross-check,
//! * [`exhaustive`] — every ray against every triangle, for tests on tiny scenes.
//!
//! Solvers call [`Visibility::occluded_batch`] with whole batches of segments (a refinement
//! step of a block, a matrix row or column), so there is one dynamic call per batch and
//! never one per ray.
//!
//! Conventions shared by all backends (so they agree ray for ray):
//! * a ray hits a triangle at parameter `t` when `tnear < t <= tfar` (Embree's rule);
//! * both faces of every triangle are hit (no back-face culling);
//! * `dir` need not be normalised; `t` is measured in units of `dir`;
//! * barycentrics follow Embree: `p = (1-u-v)·v0 + u·v1 + v·v2`;
//! * moving geometry ([`TimeSteps`]): a ray at `time` sees every vertex linearly
//!   interpolated between the two time steps around it (Embree's motion-blur rule), and
//!   static geometry ignores `time`.

use glam::Vec3;
use std::fmt;

pub use motion::TimeSteps;

pub mod bvh;
#[cfg(embree)]
#[allow(unsafe_code)]
pub mod embree;
pub mod exhaustive;
pub mod motion;

/// A ray or a shadow segment: the points `origin + t·dir` for `tnear < t <= tfar`.
///
/// `tfar` may be `f32::INFINITY` (rays towards directional lights). A ray must have finite
/// `origin` and `dir`, `dir != 0`, `0 <= tnear <= tfar` and a non-NaN `tfar`; backends may
/// treat an invalid ray as unoccluded and missing (they must never crash on one: Debian's
/// Embree aborts the process on such rays, so its wrapper filters them first).
///
/// `time` is the fraction of the shutter interval, in `[0, 1]` (0 = shutter open); it
/// only matters for geometry with [`TimeSteps`]. Static scenes trace everything at 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub tnear: f32,
    pub dir: Vec3,
    pub tfar: f32,
    pub time: f32,
}

const _: () = assert!(std::mem::size_of::<Ray>() == 36);

impl Ray {
    /// The segment from `a` to `b`, shortened at both ends by `eps` (relative: a fraction
    /// of the segment length) to avoid self-intersection at its end points.
    #[inline]
    pub fn segment(a: Vec3, b: Vec3, eps: f32) -> Ray {
        Ray {
            origin: a,
            tnear: eps,
            dir: b - a,
            tfar: 1.0 - eps,
            time: 0.0,
        }
    }

    /// The same ray at shutter time `time` (`[0, 1]`).
    #[inline]
    pub fn at_time(self, time: f32) -> Ray {
        Ray { time, ..self }
    }

    /// True when the ray is well formed (see the type's contract).
    #[inline]
    pub fn is_valid(&self) -> bool {
        self.is_valid_within(f32::MAX)
    }

    /// [`Self::is_valid`] with every origin and direction coordinate at most `limit` in
    /// magnitude (a backend's own range; `f32::MAX` is plain finiteness). One test covers
    /// several rules: `|x| <= limit` fails for NaN and ±∞, `tnear >= 0` for a NaN `tnear`,
    /// and `tnear <= tfar` then for a NaN `tfar`.
    #[inline]
    pub fn is_valid_within(&self, limit: f32) -> bool {
        let within = |v: Vec3| v.x.abs() <= limit && v.y.abs() <= limit && v.z.abs() <= limit;
        within(self.origin)
            && within(self.dir)
            && self.dir != Vec3::ZERO
            && self.tnear >= 0.0
            && self.tnear <= self.tfar
            && (0.0..=1.0).contains(&self.time)
    }

    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// The closest hit of a ray: parameter `t` (in units of the ray's `dir`), the index of the
/// triangle in the scene's global triangle list, and Embree-convention barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    pub u: f32,
    pub v: f32,
}

/// Triangle geometry handed to a backend: shared vertex positions and index triples.
/// Every index must be `< positions.len()`; positions must be finite (the scene loader
/// guarantees both). `motion`: the vertex positions at each time step when the scene moves
/// (then `positions` is step 0), `None` for a static scene.
#[derive(Clone, Copy, Debug)]
pub struct Geometry<'a> {
    pub positions: &'a [Vec3],
    pub indices: &'a [[u32; 3]],
    pub motion: Option<TimeSteps<'a>>,
}

/// Ray queries over a fixed triangle set. `Send + Sync`: one instance is shared by all
/// rayon workers.
/// Shadow rays traced by every backend in this process (one relaxed add per batch), for
/// the rays-per-second of progress lines.
static SHADOW_RAYS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Counts `n` shadow rays in [`shadow_rays_traced`].
#[inline]
pub fn count_shadow_rays(n: usize) {
    SHADOW_RAYS.fetch_add(n as u64, std::sync::atomic::Ordering::Relaxed);
}

/// Shadow rays traced so far by this process.
pub fn shadow_rays_traced() -> u64 {
    SHADOW_RAYS.load(std::sync::atomic::Ordering::Relaxed)
}

pub trait Visibility: Send + Sync {
    /// For each ray, whether any triangle blocks it (`tnear < t <= tfar`).
    /// `out.len()` must equal `rays.len()`.
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]);

    /// The closest hit along the ray, if any.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;

    /// Short name for logs, stats and file metadata (`"embree"`, `"bvh"`, `"exhaustive"`).
    fn name(&self) -> &'static str;

    /// Occlusion of one ray. Slow path: prefer [`Visibility::occluded_batch`].
    fn occluded(&self, ray: &Ray) -> bool {
        let mut out = [false];
        self.occluded_batch(std::slice::from_ref(ray), &mut out);
        out[0]
    }

    /// Closest hits of many rays. `out.len()` must equal `rays.len()`.
    fn intersect_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), out.len(), "intersect_batch: length mismatch");
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }
}

/// Which backend to build; chosen once at start-up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BackendKind {
    Embree,
    Bvh,
    Exhaustive,
}

impl BackendKind {
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Embree => "embree",
            BackendKind::Bvh => "bvh",
            BackendKind::Exhaustive => "exhaustive",
        }
    }

    /// The default: Embree when this build has it, else the pure-Rust BVH.
    pub fn default_available() -> BackendKind {
        if embree_available() {
            BackendKind::Embree
        } else {
            BackendKind::Bvh
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What to install to get the Embree backend (printed by the build script and by
/// `--backend embree` on a build without it).
pub const EMBREE_ADVICE: &str = "the Embree backend is not built in: install Debian's Embree 3 \
and libclang (`apt-get install -y libembree-dev libclang-dev`, or set EMBREE_DIR to an Embree 3 \
install) and rebuild; meanwhile use `--backend bvh`";

/// Whether this binary was built with the Embree backend.
pub fn embree_available() -> bool {
    cfg!(embree)
}

/// Errors from building a backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error("{EMBREE_ADVICE}")]
    EmbreeUnavailable,
    #[error("embree: {0}")]
    Embree(String),
    /// Vertex `index` of the geometry is not finite or beyond [`MAX_VERTEX_COORD`] (at
    /// some time step when `moving`).
    #[error("vertex {index} is not finite or beyond ±{MAX_VERTEX_COORD:e}{}", if *moving { " at some time step" } else { "" })]
    Vertex { index: usize, moving: bool },
}

impl From<BackendError> for crate::util::error::Error {
    fn from(e: BackendError) -> Self {
        crate::util::error::Error::Backend(e.to_string())
    }
}

/// The largest vertex coordinate any backend accepts: Embree's `FLT_LARGE` (1.844e18),
/// beyond which its ray-triangle arithmetic loses all precision.
pub const MAX_VERTEX_COORD: f32 = 1.844e18;

/// The first vertex (`index`, `moving`) no backend can hold, if any.
fn check_vertices(geom: &Geometry<'_>) -> Result<(), BackendError> {
    let bad = |p: &Vec3| !p.is_finite() || p.abs().max_element() > MAX_VERTEX_COORD;
    if let Some(index) = geom.positions.iter().position(bad) {
        return Err(BackendError::Vertex {
            index,
            moving: false,
        });
    }
    if let Some(m) = geom.motion {
        let n = geom.positions.len().max(1);
        if let Some(i) = m.positions.iter().position(bad) {
            return Err(BackendError::Vertex {
                index: i % n,
                moving: true,
            });
        }
    }
    Ok(())
}

/// Builds the acceleration structure of `kind` over `geom`.
pub fn build(kind: BackendKind, geom: Geometry<'_>) -> Result<Box<dyn Visibility>, BackendError> {
    check_vertices(&geom)?;
    match kind {
        BackendKind::Exhaustive => Ok(Box::new(exhaustive::ExhaustiveVisibility::new(geom))),
        BackendKind::Bvh => Ok(Box::new(bvh::BvhVisibility::new(geom))),
        #[cfg(embree)]
        BackendKind::Embree => Ok(Box::new(
            embree::EmbreeVisibility::new(geom).map_err(BackendError::Embree)?,
        )),
        #[cfg(not(embree))]
        BackendKind::Embree => Err(BackendError::EmbreeUnavailable),
    }
}
