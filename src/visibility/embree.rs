//! Embree 3 backend: a small RAII wrapper over `embree-sys`, the only unsafe code in the crate.
//!
//! * One device per process, created on first use and never released (a [`OnceLock`]); its
//!   error callback is installed right after `rtcNewDevice` and records the message in a
//!   thread-local so [`EmbreeVisibility::new`] can report it.
//! * One scene per [`EmbreeVisibility`] holding one triangle geometry whose vertex and index
//!   buffers are *shared*: they are owned by the wrapper and outlive the scene.
//! * Every ray is checked before it reaches Embree: Debian's Embree is built with assertions
//!   on and aborts the process on a NaN/inf origin or direction, a NaN `tfar` or `tnear < 0`
//!   (checked against Debian's libembree3). Invalid rays are unoccluded and miss.
//! * Occlusion batches go through packets, single rays or streams ([`BatchMode`]); the
//!   default is the fastest one measured on incoherent shadow segments (see
//!   `benches/visibility.rs` and [`BatchMode::default`]).
//!
//! * Moving geometry ([`super::TimeSteps`]): Embree's own motion blur — the geometry gets
//!   `rtcSetGeometryTimeStepCount(K)` and one shared vertex buffer per time step (slot `k`),
//!   and every ray (single, packet lane, stream) carries its `time`; Embree interpolates the
//!   vertices linearly between the steps around it, the rule the other backends copy
//!   ([`super::motion`]).
//!
//! Deliberate deviation from the Embree defaults: none. Context flag INCOHERENT (what
//! `rtcInitIntersectContext` sets; COHERENT is ~2.3× slower on shadow rays here), build
//! quality medium, no ROBUST flag (costs ~17%).

use super::{Geometry, Hit, Ray, Visibility};
use embree_sys as sys;
use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr};
use std::ptr;
use std::sync::OnceLock;

/// Embree's `FLT_LARGE`: rays with a larger |origin| or |direction| component fail its
/// `ray.valid()` assertion.
const FLT_LARGE: f32 = 1.844e18;

/// How [`EmbreeVisibility::occluded_batch`] hands rays to Embree. Selectable for the
/// benchmark and the cross-check tests; the renderer keeps the default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BatchMode {
    /// `rtcOccluded1` per ray.
    Single,
    /// `rtcOccluded8` packets; tail and invalid lanes have `valid = 0`.
    Packet8,
    /// `rtcOccluded16` packets; tail and invalid lanes have `valid = 0`.
    Packet16,
    /// `rtcOccluded1M` streams of `STREAM_CHUNK` rays.
    Stream,
}

impl BatchMode {
    pub const ALL: [BatchMode; 4] = [
        BatchMode::Single,
        BatchMode::Packet8,
        BatchMode::Packet16,
        BatchMode::Stream,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BatchMode::Single => "single",
            BatchMode::Packet8 => "packet8",
            BatchMode::Packet16 => "packet16",
            BatchMode::Stream => "stream",
        }
    }
}

impl Default for BatchMode {
    /// The fastest mode on incoherent shadow segments on this machine (`benches/visibility.rs`:
    /// 2-core shared VM, 100k random triangles, 1M segments, 82% occluded, 2 rayon threads,
    /// batches of 256). Mrays/s over four runs, single / packet8 / packet16 / stream:
    /// 1.45/1.28/1.26/1.22, 1.10/1.12/1.10/1.14, 2.49/2.44/2.42/2.33; one thread:
    /// 1.25/1.22/1.21/1.17. The modes are within noise (±5%) of each other, single rays
    /// never lose, so single it is (and it has no per-lane repacking).
    fn default() -> Self {
        BatchMode::Single
    }
}

/// Rays per `rtcOccluded1M` call.
const STREAM_CHUNK: usize = 64;

/// The process-wide Embree device.
struct Device(sys::RTCDevice);

// SAFETY: an RTCDevice is a reference-counted handle to a thread-safe object; Embree allows
// creating scenes and tracing on one device from any number of threads.
unsafe impl Send for Device {}
// SAFETY: see `Send`; the handle itself is never mutated after creation.
unsafe impl Sync for Device {}

static DEVICE: OnceLock<Result<Device, String>> = OnceLock::new();

thread_local! {
    /// The last message the error callback received on this thread.
    static LAST_ERROR: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Embree's error callback. Must not panic (it is called from C): no indexing, no unwrap,
/// thread-local access through `try_with`, and a failed borrow just drops the message.
extern "C" fn on_error(_user: *mut c_void, code: sys::RTCError, msg: *const c_char) {
    let text = if msg.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the duration of the call.
        unsafe { CStr::from_ptr(msg) }
            .to_string_lossy()
            .into_owned()
    };
    let _ = LAST_ERROR.try_with(|slot| {
        if let Ok(mut slot) = slot.try_borrow_mut() {
            *slot = Some(format!("{} (error code {code})", text));
        }
    });
}

/// Takes the message recorded on this thread, if any.
fn take_error() -> Option<String> {
    LAST_ERROR
        .try_with(|slot| slot.try_borrow_mut().ok().and_then(|mut s| s.take()))
        .ok()
        .flatten()
}

/// The shared device, created on first call.
fn device() -> Result<sys::RTCDevice, String> {
    let dev = DEVICE.get_or_init(|| {
        // SAFETY: a null config string selects the defaults.
        let device = unsafe { sys::rtcNewDevice(ptr::null()) };
        if device.is_null() {
            // SAFETY: querying the error of a null device is how Embree reports creation failure.
            let code = unsafe { sys::rtcGetDeviceError(ptr::null_mut()) };
            return Err(format!("rtcNewDevice failed (error code {code})"));
        }
        // SAFETY: `device` is valid; `on_error` has the required signature, never unwinds and
        // ignores the (null) user pointer.
        unsafe { sys::rtcSetDeviceErrorFunction(device, Some(on_error), ptr::null_mut()) };
        Ok(Device(device))
    });
    dev.as_ref().map(|d| d.0).map_err(Clone::clone)
}

/// A committed Embree scene over one triangle mesh. Immutable after [`EmbreeVisibility::new`];
/// queries may run from any number of threads.
pub struct EmbreeVisibility {
    scene: sys::RTCScene,
    mode: BatchMode,
    /// Vertex buffer shared with Embree: xyz per vertex plus one padding float (Embree reads
    /// the last vertex with a 16-byte load). Must outlive `scene`.
    _vertices: Vec<f32>,
    /// Index buffer shared with Embree. Must outlive `scene`.
    _indices: Vec<[u32; 3]>,
}

// SAFETY: the scene is committed in `new` and never modified afterwards; Embree documents
// concurrent `rtcOccluded*`/`rtcIntersect*` calls on a committed scene as thread-safe (each
// call uses its own intersect context on the caller's stack). The shared buffers are owned
// and only read.
unsafe impl Send for EmbreeVisibility {}
// SAFETY: see `Send`.
unsafe impl Sync for EmbreeVisibility {}

impl EmbreeVisibility {
    /// Builds and commits the scene. Fails on out-of-range indices, non-finite or huge
    /// (> 1.8e18) positions, or when Embree reports an error.
    pub fn new(geom: Geometry<'_>) -> Result<Self, String> {
        let n_verts = geom.positions.len();
        if let Some((i, _)) = geom
            .indices
            .iter()
            .enumerate()
            .find(|(_, tri)| tri.iter().any(|&v| v as usize >= n_verts))
        {
            return Err(format!(
                "triangle {i} has a vertex index out of range ({n_verts} vertices)"
            ));
        }
        if let Some(i) = geom
            .positions
            .iter()
            .position(|p| !p.is_finite() || p.abs().max_element() > FLT_LARGE)
        {
            return Err(format!("vertex {i} is not finite or too large"));
        }
        if geom.indices.len() > u32::MAX as usize - 1 || n_verts > u32::MAX as usize {
            return Err("too many triangles or vertices for Embree".to_string());
        }

        let steps = geom.motion.map_or(1, |m| m.steps);
        if let Some(m) = geom.motion {
            if m.steps < 2 || m.positions.len() != m.steps * n_verts {
                return Err("time steps do not match the vertex count".to_string());
            }
            if m.positions
                .iter()
                .any(|p| !p.is_finite() || p.abs().max_element() > FLT_LARGE)
            {
                return Err("a moving vertex is not finite or too large".to_string());
            }
        }
        let device = device()?;
        // All time steps back to back (step 0 alone for a static scene).
        let mut vertices: Vec<f32> = Vec::with_capacity(3 * n_verts * steps + 1);
        match geom.motion {
            None => vertices.extend(geom.positions.iter().flat_map(|p| p.to_array())),
            Some(m) => vertices.extend(m.positions.iter().flat_map(|p| p.to_array())),
        }
        vertices.push(0.0);
        let indices: Vec<[u32; 3]> = geom.indices.to_vec();

        take_error();
        // SAFETY: `device` is a live device (never released). The geometry's buffers point
        // into `vertices` and `indices`, whose heap storage is moved (not reallocated) into
        // the returned value and so outlives the scene, released in `Drop` before the fields.
        // Item counts and strides match the buffers (12-byte vertices plus 4 padding bytes,
        // 12-byte index triples); every index was checked above. With `steps` time steps,
        // slot `k`'s buffer starts at byte offset `12·n_verts·k` of `vertices`, which holds
        // `steps·n_verts` vertices (checked above) plus the padding float.
        let scene = unsafe {
            let scene = sys::rtcNewScene(device);
            if scene.is_null() {
                return Err(take_error().unwrap_or_else(|| "rtcNewScene failed".into()));
            }
            if !indices.is_empty() {
                let g = sys::rtcNewGeometry(device, sys::RTC_GEOMETRY_TYPE_TRIANGLE);
                if steps > 1 {
                    sys::rtcSetGeometryTimeStepCount(g, steps as u32);
                }
                for k in 0..steps {
                    sys::rtcSetSharedGeometryBuffer(
                        g,
                        sys::RTC_BUFFER_TYPE_VERTEX,
                        k as u32,
                        sys::RTC_FORMAT_FLOAT3,
                        vertices.as_ptr().cast(),
                        12 * n_verts * k,
                        12,
                        n_verts,
                    );
                }
                sys::rtcSetSharedGeometryBuffer(
                    g,
                    sys::RTC_BUFFER_TYPE_INDEX,
                    0,
                    sys::RTC_FORMAT_UINT3,
                    indices.as_ptr().cast(),
                    0,
                    12,
                    indices.len(),
                );
                sys::rtcCommitGeometry(g);
                sys::rtcAttachGeometry(scene, g);
                // The scene keeps its own reference.
                sys::rtcReleaseGeometry(g);
            }
            sys::rtcCommitScene(scene);
            let code = sys::rtcGetDeviceError(device);
            if code != sys::RTC_ERROR_NONE {
                sys::rtcReleaseScene(scene);
                let msg = take_error().unwrap_or_else(|| format!("error code {code}"));
                return Err(format!("scene build failed: {msg}"));
            }
            scene
        };
        Ok(EmbreeVisibility {
            scene,
            mode: BatchMode::default(),
            _vertices: vertices,
            _indices: indices,
        })
    }

    /// The same scene with another occlusion batch mode (benchmarks and tests).
    pub fn with_batch_mode(mut self, mode: BatchMode) -> Self {
        self.mode = mode;
        self
    }

    pub fn batch_mode(&self) -> BatchMode {
        self.mode
    }

    /// A fresh intersect context (incoherent rays, no filter).
    #[inline]
    fn context() -> sys::RTCIntersectContext {
        let mut ctx = sys::RTCIntersectContext::default();
        // SAFETY: `ctx` is a valid, writable RTCIntersectContext.
        unsafe { sys::rtcInitIntersectContext(&mut ctx) };
        ctx
    }

    fn occluded_single(&self, rays: &[Ray], out: &mut [bool]) {
        let mut ctx = Self::context();
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = embree_valid(ray) && {
                let mut r = to_rtc(ray);
                // SAFETY: committed scene, valid context, and a ray that passed `embree_valid`.
                unsafe { sys::rtcOccluded1(self.scene, &mut ctx, &mut r) };
                r.tfar == f32::NEG_INFINITY
            };
        }
    }

    fn occluded_stream(&self, rays: &[Ray], out: &mut [bool]) {
        let mut ctx = Self::context();
        // An inactive stand-in for invalid rays: `tnear == tfar == 0` can hit nothing.
        let idle = to_rtc(&Ray {
            origin: glam::Vec3::ZERO,
            tnear: 0.0,
            dir: glam::Vec3::X,
            tfar: 0.0,
            time: 0.0,
        });
        let mut buf = [idle; STREAM_CHUNK];
        for (rs, os) in rays.chunks(STREAM_CHUNK).zip(out.chunks_mut(STREAM_CHUNK)) {
            for (b, r) in buf.iter_mut().zip(rs) {
                *b = if embree_valid(r) { to_rtc(r) } else { idle };
            }
            // SAFETY: `buf` holds `rs.len()` initialised, valid rays with a 48-byte stride.
            unsafe {
                sys::rtcOccluded1M(
                    self.scene,
                    &mut ctx,
                    buf.as_mut_ptr(),
                    rs.len() as u32,
                    std::mem::size_of::<sys::RTCRay>(),
                )
            };
            for ((o, b), r) in os.iter_mut().zip(&buf).zip(rs) {
                *o = b.tfar == f32::NEG_INFINITY && embree_valid(r);
            }
        }
    }
}

/// The lane mask of an `N`-wide packet call. Embree requires it aligned like the packet
/// (16, 32, 64 bytes for 4, 8, 16 lanes); a bare `[i32; N]` is only 4-aligned and made
/// `rtcOccluded8` crash inside Embree on an unlucky stack layout.
#[repr(C, align(64))]
struct LaneMask<const N: usize>([i32; N]);

/// Packet occlusion for width `$n` with packet type `$ty` and entry point `$f`.
macro_rules! packet_occluded {
    ($name:ident, $n:literal, $ty:ty, $f:path) => {
        impl EmbreeVisibility {
            fn $name(&self, rays: &[Ray], out: &mut [bool]) {
                let mut ctx = Self::context();
                for (rs, os) in rays.chunks($n).zip(out.chunks_mut($n)) {
                    let mut mask = LaneMask([0i32; $n]);
                    let valid = &mut mask.0;
                    let mut p = <$ty>::default();
                    for (i, r) in rs.iter().enumerate() {
                        if !embree_valid(r) {
                            continue;
                        }
                        valid[i] = -1;
                        p.org_x[i] = r.origin.x;
                        p.org_y[i] = r.origin.y;
                        p.org_z[i] = r.origin.z;
                        p.tnear[i] = r.tnear;
                        p.dir_x[i] = r.dir.x;
                        p.dir_y[i] = r.dir.y;
                        p.dir_z[i] = r.dir.z;
                        p.tfar[i] = r.tfar;
                        p.time[i] = r.time;
                        p.mask[i] = u32::MAX;
                    }
                    if valid.iter().all(|&v| v == 0) {
                        os.fill(false);
                        continue;
                    }
                    // SAFETY: `p` is a properly aligned packet (bindgen's `repr(align)`),
                    // the mask is 64-byte aligned (`LaneMask`), every active lane holds a
                    // ray that passed `embree_valid`, inactive lanes (invalid rays and the
                    // tail past `rs.len()`) have `valid = 0`.
                    unsafe { $f(valid.as_ptr(), self.scene, &mut ctx, &mut p) };
                    for (i, o) in os.iter_mut().enumerate() {
                        *o = valid[i] != 0 && p.tfar[i] == f32::NEG_INFINITY;
                    }
                }
            }
        }
    };
}

packet_occluded!(occluded_packet8, 8, sys::RTCRay8, sys::rtcOccluded8);
packet_occluded!(occluded_packet16, 16, sys::RTCRay16, sys::rtcOccluded16);

/// [`Ray::is_valid`] within Embree's own bound on coordinates (`FLT_LARGE`).
#[inline]
fn embree_valid(r: &Ray) -> bool {
    r.is_valid_within(FLT_LARGE)
}

#[inline]
fn to_rtc(r: &Ray) -> sys::RTCRay {
    sys::RTCRay {
        org_x: r.origin.x,
        org_y: r.origin.y,
        org_z: r.origin.z,
        tnear: r.tnear,
        dir_x: r.dir.x,
        dir_y: r.dir.y,
        dir_z: r.dir.z,
        time: r.time,
        tfar: r.tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

impl Visibility for EmbreeVisibility {
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        super::count_shadow_rays(rays.len());
        assert_eq!(rays.len(), out.len(), "occluded_batch: length mismatch");
        match self.mode {
            BatchMode::Single => self.occluded_single(rays, out),
            BatchMode::Packet8 => self.occluded_packet8(rays, out),
            BatchMode::Packet16 => self.occluded_packet16(rays, out),
            BatchMode::Stream => self.occluded_stream(rays, out),
        }
    }

    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !embree_valid(ray) {
            return None;
        }
        let mut ctx = Self::context();
        let mut rh = sys::RTCRayHit {
            ray: to_rtc(ray),
            hit: sys::RTCHit {
                primID: sys::RTC_INVALID_GEOMETRY_ID,
                geomID: sys::RTC_INVALID_GEOMETRY_ID,
                instID: [sys::RTC_INVALID_GEOMETRY_ID; 1],
                ..Default::default()
            },
        };
        // SAFETY: committed scene, valid context, and a ray that passed `embree_valid`.
        unsafe { sys::rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        (rh.hit.geomID != sys::RTC_INVALID_GEOMETRY_ID).then_some(Hit {
            t: rh.ray.tfar,
            prim: rh.hit.primID,
            u: rh.hit.u,
            v: rh.hit.v,
        })
    }

    fn name(&self) -> &'static str {
        "embree"
    }
}

impl Drop for EmbreeVisibility {
    fn drop(&mut self) {
        // SAFETY: `scene` was created in `new` and is released exactly once, here; no query
        // can be running (we hold `&mut self`). The shared buffers are dropped afterwards.
        unsafe { sys::rtcReleaseScene(self.scene) };
    }
}
