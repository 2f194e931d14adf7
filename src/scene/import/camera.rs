//! The camera as a front end declares it ([`CameraDesc`]) made into the renderer's
//! [`Camera`], and the scene-wide options ([`Options`]: image size, samples, depth).
//!
//! pbrt's camera space is left-handed (raster `x` grows along camera `+x`); when the
//! declared camera-to-world transform keeps handedness, the image seen through a
//! right-handed camera would be mirrored, so the whole world is reflected about the
//! camera's vertical plane instead ([`Options::mirror`]; images and all lighting are
//! unchanged by a reflection of everything). The front end applies that mirror to what
//! it places after the camera is set.
//!
//! `--width` and `--height` override the declared image size under the same bounds as
//! the TOML path.

use super::{At, Importer};
use crate::scene::{flag_in, Camera, Overrides};
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3, Vec3};
use std::path::Path;

/// The camera as declared: world-from-camera (mirrored if needed) and lens.
#[derive(Clone, Debug)]
pub struct CameraDesc {
    pub(crate) world_from_camera: DMat4,
    /// Degrees, spanning the image along `fov_axis`.
    pub(crate) fov: f64,
    pub(crate) fov_axis: FovAxis,
    pub(crate) lens_radius: f64,
    pub(crate) focal_distance: f64,
    pub(crate) at: At,
}

/// The image extent a camera's field of view spans (pbrt: the shorter axis; Mitsuba:
/// `fov_axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Smaller,
    Larger,
    Diagonal,
}

impl FovAxis {
    /// The vertical field of view (degrees) of `fov` along this axis on a `w × h` image.
    pub fn vertical(self, fov: f64, w: usize, h: usize) -> f64 {
        let (w, h) = (w as f64, h as f64);
        let extent = match self {
            FovAxis::X => w,
            FovAxis::Y => h,
            FovAxis::Smaller => w.min(h),
            FovAxis::Larger => w.max(h),
            FovAxis::Diagonal => w.hypot(h),
        };
        let half = (0.5 * fov.to_radians()).tan();
        (2.0 * (half * h / extent).atan()).to_degrees()
    }
}

/// The scene-wide options (in a pbrt file, what the statements before `WorldBegin` set).
#[derive(Clone, Debug)]
pub struct Options {
    /// Reflection applied to the world so that the camera is right-handed (module doc).
    pub mirror: DMat4,
    pub camera: Option<CameraDesc>,
    /// The medium the camera is in (the outside medium when `Camera` was read).
    pub camera_medium: Option<(String, At)>,
    pub(crate) size: (f64, f64, Option<At>),
    pub(crate) spp: (f64, Option<At>),
    /// pbrt's `maxdepth`: path vertices from the camera (light-path bounces + 1).
    pub(crate) maxdepth: (f64, Option<At>),
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mirror: DMat4::IDENTITY,
            camera: None,
            camera_medium: None,
            size: (1280.0, 720.0, None),
            spp: (16.0, None),
            maxdepth: (5.0, None),
        }
    }
}

/// The final value of an integer setting: the flag's if given, else the file's, both held
/// to `range`.
pub(crate) fn resolve<T: TryInto<i64> + Copy + std::fmt::Display>(
    flag: (Option<T>, &str),
    file: (f64, &str, Option<&At>),
    range: std::ops::RangeInclusive<i64>,
) -> Result<i64> {
    if let Some(f) = flag.0 {
        return flag_in(f, flag.1, range);
    }
    let (v, key, at) = file;
    if v.fract() == 0.0 && v >= *range.start() as f64 && v <= *range.end() as f64 {
        return Ok(v as i64);
    }
    let msg = format!(
        "{key} must be in {}..={}, got {v}",
        range.start(),
        range.end()
    );
    Err(match at {
        Some(at) => Error::input(&at.0, Some(at.1), msg),
        None => Error::Usage(msg),
    })
}

pub(crate) fn position_checked(what: &str, p: DVec3, at: &At) -> Result<Vec3> {
    let p = p.as_vec3();
    if crate::util::limits::position_ok(p) {
        Ok(p)
    } else {
        Err(Error::input(
            &at.0,
            Some(at.1),
            format!(
                "{what} position ({}, {}, {}) {}",
                p.x,
                p.y,
                p.z,
                crate::util::limits::position_rule()
            ),
        ))
    }
}

impl Importer {
    /// Sets the camera from a right-handed view of `c.world_from_camera` (camera `+z`
    /// forward, `+y` up, `+x` along raster `x`): when that frame is left-handed the world
    /// is reflected about the camera's vertical plane ([`Options::mirror`]) so that the
    /// image is not flipped. `what` names the statement in errors.
    pub(crate) fn set_camera(&mut self, mut c: CameraDesc, what: &str) -> Result<()> {
        let wfc = c.world_from_camera;
        if !wfc.is_finite() || wfc.determinant() == 0.0 {
            return Err(Error::input(
                &c.at.0,
                Some(c.at.1),
                format!("{what}: the transform is not invertible"),
            ));
        }
        let eye = wfc.transform_point3(DVec3::ZERO);
        let fwd = wfc.transform_vector3(DVec3::Z);
        let up = wfc.transform_vector3(DVec3::Y);
        let right = wfc.transform_vector3(DVec3::X);
        let n = fwd.cross(up).normalize_or_zero();
        let o = &mut self.options;
        o.mirror = if right.dot(n) < 0.0 {
            let reflect = DMat4::from_mat3(
                glam::DMat3::IDENTITY - 2.0 * glam::DMat3::from_cols(n * n.x, n * n.y, n * n.z),
            );
            DMat4::from_translation(eye) * reflect * DMat4::from_translation(-eye)
        } else {
            DMat4::IDENTITY
        };
        c.world_from_camera = o.mirror * wfc;
        o.camera = Some(c);
        Ok(())
    }

    /// The renderer's camera for the declared one at the image size of the options
    /// (or the command line's).
    pub(crate) fn camera(&self, path: &Path, ov: &Overrides) -> Result<Camera> {
        let o = &self.options;
        let (xres, yres, film_at) = &o.size;
        let dims = 1..=crate::util::limits::MAX_IMAGE_DIM as i64;
        let w = resolve(
            (ov.width, "--width"),
            (*xres, "Film xresolution", film_at.as_ref()),
            dims.clone(),
        )? as usize;
        let h = resolve(
            (ov.height, "--height"),
            (*yres, "Film yresolution", film_at.as_ref()),
            dims,
        )? as usize;
        let Some(c) = &o.camera else {
            return Err(Error::input(
                path,
                None,
                "the scene has no WorldBegin (and so no camera)",
            ));
        };
        let err = |msg: &str| Error::input(&c.at.0, Some(c.at.1), msg.to_string());
        if !(c.fov > 0.0 && c.fov < 180.0) {
            return Err(err("Camera: fov must be in (0, 180) degrees"));
        }
        // The renderer's camera takes the vertical field of view.
        let fov_y = c.fov_axis.vertical(c.fov, w, h).to_radians();
        let m = c.world_from_camera;
        let eye = m.transform_point3(DVec3::ZERO);
        let fwd = m.transform_vector3(DVec3::Z).normalize_or_zero();
        let up = m.transform_vector3(DVec3::Y).normalize_or_zero();
        let eye = position_checked("camera", eye, &c.at)?;
        let cam = Camera::new(
            eye,
            eye + fwd.as_vec3(),
            up.as_vec3(),
            fov_y.to_degrees() as f32,
            w,
            h,
        )
        .ok_or_else(|| err("Camera: the transform is degenerate"))?;
        // Finite as the camera's f32, too.
        if !((c.lens_radius as f32).is_finite()
            && c.lens_radius >= 0.0
            && (c.focal_distance as f32).is_finite()
            && c.focal_distance > 0.0)
        {
            return Err(err(
                "Camera: lensradius must be >= 0 and focaldistance > 0, both finite",
            ));
        }
        Ok(cam.with_lens(c.lens_radius as f32, c.focal_distance as f32))
    }
}
