//! The scene file: TOML, read with serde. Unknown keys are errors (Mitsuba 3's parser is
//! as strict), reported with the file and line.
//!
//! ```toml
//! [camera]
//! position = [0.0, 1.0, 6.8]
//! target = [0.0, 1.0, 0.0]
//! up = [0.0, 1.0, 0.0]
//! fov_y = 19.5          # vertical field of view, degrees
//! width = 256
//! height = 256
//!
//! [[mesh]]
//! file = "CornellBox-Original.obj"   # relative to this file; its MTL is honoured
//! scale = 1.0                        # or [sx, sy, sz]; optional
//! translate = [0.0, 0.0, 0.0]        # optional; applied after scale
//!
//! [[light]]
//! type = "point"
//! position = [0.0, 1.5, 0.0]
//! intensity = [1.0, 1.0, 1.0]        # W/sr
//!
//! [[light]]
//! type = "directional"
//! direction = [0.0, -1.0, 0.0]       # direction of travel
//! irradiance = [1.0, 1.0, 1.0]       # W/m² on a surface facing the light
//!
//! [[medium]]          # optional, at most one: homogeneous fog
//! sigma_a = 0.05      # absorption per scene unit
//! sigma_s = 0.2       # scattering per scene unit
//! g = 0.0             # optional; only 0 (isotropic phase function)
//! box = [[-1.0, 0.0, -1.0], [1.0, 2.0, 1.0]]   # optional; absent = all of space
//! samples = 4         # optional: volume gather points per camera ray
//!
//! [vpl]
//! count = 100000      # target number of VPLs (light paths are traced until reached)
//! max_bounces = 4     # 0 = direct light only
//! clamp = 50.0        # optional: upper bound on the geometric term, 1/m²
//! seed = 1
//! ```

use crate::util::error::{line_of, Error, Result};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub camera: CameraDesc,
    #[serde(default)]
    pub mesh: Vec<MeshDesc>,
    #[serde(default)]
    pub light: Vec<Spanned<LightDesc>>,
    #[serde(default)]
    pub vpl: VplDesc,
    /// At most one homogeneous medium ([`super::medium`]).
    #[serde(default)]
    pub medium: Vec<Spanned<MediumDesc>>,
    /// `[render]`: defaults of the render itself, each overridden by its flag.
    #[serde(default)]
    pub render: RenderDesc,
}

/// `[render]`: `spp` (camera samples per pixel, `--spp`) and `method` (`--method`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderDesc {
    #[serde(default = "default_spp")]
    pub spp: Spanned<i64>,
    pub method: Option<Spanned<String>>,
    pub seed: Option<Spanned<i64>>,
}

impl Default for RenderDesc {
    fn default() -> Self {
        RenderDesc {
            spp: default_spp(),
            method: None,
            seed: None,
        }
    }
}

fn default_spp() -> Spanned<i64> {
    Spanned::new(0..0, 1)
}

/// `[[medium]]`: a homogeneous medium ([`super::medium::Medium`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediumDesc {
    /// Absorption coefficient σa per scene unit (≥ 0).
    pub sigma_a: Spanned<f32>,
    /// Scattering coefficient σs per scene unit (≥ 0).
    pub sigma_s: Spanned<f32>,
    /// Henyey–Greenstein asymmetry; only 0 (isotropic) is accepted.
    pub g: Option<Spanned<f32>>,
    /// `[[x0, y0, z0], [x1, y1, z1]]`: the box the medium fills [default: all of space].
    #[serde(rename = "box")]
    pub region: Option<Spanned<[[f32; 3]; 2]>>,
    /// Volume gather points per camera ray [default: 4].
    pub samples: Option<Spanned<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub position: Spanned<[f32; 3]>,
    pub target: Spanned<[f32; 3]>,
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    pub fov_y: Spanned<f32>,
    pub width: Spanned<i64>,
    pub height: Spanned<i64>,
    /// Thin-lens radius (scene units); absent or 0 = pinhole.
    pub aperture: Option<Spanned<f32>>,
    /// Distance to the plane in focus [default: |target − position|].
    pub focus_distance: Option<Spanned<f32>>,
    /// Shutter interval `[open, close]` (seconds); absent = static scene, no time samples.
    pub shutter: Option<Spanned<[f32; 2]>>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f32),
    PerAxis([f32; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshDesc {
    pub file: Spanned<String>,
    pub scale: Option<Scale>,
    pub translate: Option<[f32; 3]>,
    /// Rigid motion between shutter open and close ([`MotionDesc`]); needs a shutter.
    pub motion: Option<Spanned<MotionDesc>>,
}

/// `[mesh.motion]`: the mesh's placement at shutter open is the one given by `scale` and
/// `translate`; at shutter fraction `s ∈ [0, 1]` a vertex `p` is at
/// `pivot + R(axis, s·rotate_angle)·(p − pivot) + s·translate` (constant linear and angular
/// velocity), sampled at `steps` equally spaced times and interpolated linearly between
/// them ([`crate::visibility::motion`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionDesc {
    /// Displacement (scene units) from shutter open to close.
    pub translate: Option<[f32; 3]>,
    /// Rotation axis (any length > 0), needed with `rotate_angle`.
    pub rotate_axis: Option<[f32; 3]>,
    /// Rotation (degrees, right-handed about the axis) from shutter open to close.
    pub rotate_angle: Option<f32>,
    /// Centre of the rotation [default: the centre of the mesh's bounding box at open].
    pub pivot: Option<[f32; 3]>,
    /// Time steps, 2..=129 [default: 2 without rotation, else one step per 5° plus one].
    pub steps: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightDesc {
    /// Isotropic point light; `intensity` in W/sr.
    Point {
        position: [f32; 3],
        intensity: [f32; 3],
    },
    /// Spot light at `position` pointing along `direction`: `intensity` (W/sr) on the
    /// axis, full out to `falloff_start` degrees from it, smoothly down to zero at
    /// `cone_angle` degrees (defaults 30 and 0.8 × `cone_angle`).
    Spot {
        position: [f32; 3],
        direction: [f32; 3],
        intensity: [f32; 3],
        cone_angle: Option<f32>,
        falloff_start: Option<f32>,
    },
    /// Light from a direction infinitely far away; `direction` is the direction of travel,
    /// `irradiance` in W/m² on a surface perpendicular to it.
    Directional {
        direction: [f32; 3],
        irradiance: [f32; 3],
    },
    /// Radiance from infinitely far away: a lat-long map (`file`, OpenEXR or Radiance
    /// `.hdr`, row 0 at the zenith, `+y` up) or one constant `radiance` (W/m²/sr), times
    /// `scale`, turned by `rotation` degrees about `+y`.
    Environment {
        file: Option<String>,
        radiance: Option<[f32; 3]>,
        scale: Option<f32>,
        rotation: Option<f32>,
    },
    /// Preetham et al. 1999 sky plus the sun disc ([`crate::light::sky`]); `sun_direction`
    /// points towards the sun.
    #[serde(rename = "sun_sky")]
    SunSky {
        sun_direction: [f32; 3],
        turbidity: Option<f32>,
        sky_scale: Option<f32>,
        sun_scale: Option<f32>,
        /// W/m² on a surface facing the sun, before `sun_scale` (default 100 each).
        sun_irradiance: Option<[f32; 3]>,
        sun_radius_scale: Option<f32>,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VplDesc {
    #[serde(default = "default_count")]
    pub count: Spanned<i64>,
    #[serde(default = "default_bounces")]
    pub max_bounces: Spanned<i64>,
    pub clamp: Option<Spanned<f32>>,
    /// Directional VPLs an environment light becomes.
    pub env_count: Option<Spanned<i64>>,
    /// `"uniform"` or `"importance"`.
    pub distribution: Option<Spanned<String>>,
    #[serde(default = "default_seed")]
    pub seed: Spanned<i64>,
}

impl Default for VplDesc {
    fn default() -> Self {
        VplDesc {
            count: default_count(),
            max_bounces: default_bounces(),
            clamp: None,
            env_count: None,
            distribution: None,
            seed: default_seed(),
        }
    }
}

fn default_count() -> Spanned<i64> {
    Spanned::new(0..0, 10_000)
}
fn default_bounces() -> Spanned<i64> {
    Spanned::new(0..0, 4)
}
fn default_seed() -> Spanned<i64> {
    Spanned::new(0..0, 1)
}

/// Reads and parses the scene file (syntax, types and unknown keys only; values are
/// validated by the caller through [`Checker`]).
pub fn parse(path: &Path) -> Result<(SceneFile, String)> {
    let text = crate::util::input::read_to_string(path)?;
    parse_str(path, text)
}

/// [`parse`] of text already read (`path` names it in errors).
pub fn parse_str(path: &Path, text: String) -> Result<(SceneFile, String)> {
    match toml::from_str::<SceneFile>(&text) {
        Ok(f) => Ok((f, text)),
        Err(e) => {
            let msg = e.message().trim().replace('\n', " ");
            let line = e.span().map(|s| {
                unknown_key(&msg)
                    .and_then(|key| key_line(&text, s.clone(), key))
                    .unwrap_or_else(|| line_of(&text, s.start))
            });
            Err(Error::input(path, line, msg))
        }
    }
}

/// The key of serde's "unknown field `key`, expected …" message.
fn unknown_key(msg: &str) -> Option<&str> {
    let rest = msg.strip_prefix("unknown field `")?;
    rest.split_once('`').map(|(key, _)| key)
}

/// The line of `key = …` in the table that `span` points at. Serde reports an unknown
/// field of an array-of-tables entry (and of an internally tagged one such as
/// `[[light]]`) with the span of a table header, not of the key, and not always of the
/// entry that holds it, so the key is looked up from the span's first line through the
/// following entries of the same array (and their sub-tables), up to the next other
/// header past the span. The first match is taken: an earlier entry where the same key
/// is valid would be named instead (rare: the fields of the entry kinds barely overlap).
fn key_line(text: &str, span: std::ops::Range<usize>, key: &str) -> Option<usize> {
    let first = line_of(text, span.start);
    let mut offset = 0;
    let mut header: Option<String> = None;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        let start = offset;
        offset += l.len();
        if i + 1 < first {
            continue;
        }
        let t = l.trim_start();
        if t.starts_with('[') {
            let name = t.trim_matches(|c: char| c == '[' || c == ']' || c.is_whitespace());
            let name = name
                .split('#')
                .next()
                .unwrap_or("")
                .trim_end_matches([']', ' ']);
            let base = name.split('.').next().unwrap_or("").to_string();
            match &header {
                None => header = Some(base),
                Some(h) if *h == base => {}
                Some(_) if start >= span.end => return None,
                Some(_) => {}
            }
        }
        let name = t
            .strip_prefix('"')
            .and_then(|r| r.strip_prefix(key)?.strip_prefix('"'))
            .or_else(|| t.strip_prefix('\'')?.strip_prefix(key)?.strip_prefix('\''))
            .or_else(|| t.strip_prefix(key));
        if name.is_some_and(|r| r.trim_start().starts_with('=')) {
            return Some(i + 1);
        }
    }
    None
}

/// Reports value errors at the line of the offending key.
pub struct Checker<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

impl Checker<'_> {
    pub fn error<T>(&self, value: &Spanned<T>, msg: impl Into<String>) -> Error {
        let span = value.span();
        let line = (span.end > 0).then(|| line_of(self.text, span.start));
        Error::input(self.path, line, msg)
    }
}
