//! The pbrt-v4 statements before `WorldBegin` that set scene-wide options: `Camera`,
//! `Film`, `Sampler`, `Integrator` (what they mean for the scene is
//! [`crate::scene::import::camera`]'s and [`crate::scene::import::assemble`]'s).
//!
//! * `Camera "perspective"`: `fov` spans the shorter image axis (pbrt-v4's default screen
//!   window); `lensradius`, `focaldistance` give the thin lens.
//! * `Film` `xresolution`/`yresolution` (1280 × 720) are the default size,
//!   `Sampler` `pixelsamples` (16) the default spp, `Integrator` `maxdepth` (5) the depth.

use super::{At, Parser};
use crate::scene::import::camera::{CameraDesc, FovAxis};
use crate::scene::import::params::{excerpt, Params};
use crate::util::error::Result;

impl Parser {
    /// `Camera`, `Film`, `Sampler`, `Integrator`.
    pub(crate) fn option(&mut self, name: &str, ty: &str, ps: &Params, at: &At) -> Result<()> {
        match name {
            "Camera" => {
                let wfc = self.imp.state.ctm.inverse();
                self.imp.set_camera(
                    CameraDesc {
                        world_from_camera: wfc,
                        fov: ps.float_or("fov", 90.0),
                        fov_axis: FovAxis::Smaller,
                        lens_radius: ps.float_or("lensradius", 0.0),
                        focal_distance: ps.float_or("focaldistance", 1e6),
                        at: at.clone(),
                    },
                    "Camera",
                )?;
                let o = &mut self.imp.options;
                let world_from_camera = o.camera.as_ref().map_or(wfc, |c| c.world_from_camera);
                o.camera_medium = self.imp.state.outside.clone().map(|n| (n, at.clone()));
                self.coordinate_systems
                    .insert("camera".into(), world_from_camera);
                self.imp.known_type(
                    at,
                    "camera",
                    ty,
                    &["perspective", "orthographic", "realistic", "spherical"],
                )?;
                if ty != "perspective" {
                    self.imp.approx(
                        at,
                        format!("camera {} rendered as perspective", excerpt(ty)),
                    );
                    for p in &ps.list {
                        ps.ignore(&p.name);
                    }
                }
                for k in ["screenwindow", "frameaspectratio"] {
                    if ps.get(k, &["float"]).is_some() {
                        self.imp.approx(at, format!("camera {k} ignored"));
                    }
                }
                ps.ignore("shutteropen");
                ps.ignore("shutterclose");
            }
            "Film" => {
                let o = &mut self.imp.options;
                o.size = (
                    ps.int("xresolution").unwrap_or(1280.0),
                    ps.int("yresolution").unwrap_or(720.0),
                    Some(at.clone()),
                );
                // What pbrt-v4's films read besides the resolution and crop (nothing the
                // image here depends on).
                for k in [
                    "filename",
                    "diagonal",
                    "iso",
                    "whitebalance",
                    "sensor",
                    "maxcomponentvalue",
                    "savefp16",
                    "exposuretime",
                    "coordinatesystem",
                    "nbuckets",
                    "lambdamin",
                    "lambdamax",
                ] {
                    ps.ignore(k);
                }
                let crop = [
                    ps.get("cropwindow", &["float"]).is_some(),
                    ps.get("pixelbounds", &["integer"]).is_some(),
                ];
                if crop.contains(&true) {
                    self.imp
                        .approx(at, "film crop window ignored (whole image rendered)");
                }
            }
            "Sampler" => {
                let o = &mut self.imp.options;
                o.spp = (ps.int("pixelsamples").unwrap_or(16.0), Some(at.clone()));
                // What pbrt-v4's samplers read besides the count.
                for k in ["seed", "randomization", "jitter", "xsamples", "ysamples"] {
                    ps.ignore(k);
                }
            }
            "Integrator" => {
                let o = &mut self.imp.options;
                o.maxdepth = (ps.int("maxdepth").unwrap_or(5.0), Some(at.clone()));
                // What pbrt-v4's integrators read besides the depth (the method here is
                // the command line's).
                for k in [
                    "regularize",
                    "lightsampler",
                    "bootstrapsamples",
                    "chains",
                    "cossample",
                    "filename",
                    "function",
                    "imagefilename",
                    "largestepprobability",
                    "maxdistance",
                    "mutationsperpixel",
                    "photonsperiteration",
                    "radius",
                    "samplebsdf",
                    "samplelights",
                    "seed",
                    "sigma",
                    "skipbad",
                    "visualizestrategies",
                    "visualizeweights",
                ] {
                    ps.ignore(k);
                }
            }
            _ => {}
        }
        Ok(())
    }
}
