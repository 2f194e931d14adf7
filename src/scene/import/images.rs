//! Image textures (pbrt's and Mitsuba's alike): PNG, TGA and JPEG through `image`
//! (sRGB-decoded unless the texture's `encoding` is `linear`), OpenEXR and PFM as linear
//! RGB. Every decoded size is reserved in the scene's memory estimate from the header
//! before the texels exist.

use super::materials::Tex;
use super::{At, Importer};
use crate::math::Rgb;
use crate::scene::material::Texture;
use crate::util::error::{Error, Result};
use std::path::Path;

impl Importer {
    /// The image at `path` as a texture index, for a scene element at `at` that scales it
    /// by `scale`. The outer error is for texels that, times `scale`, are not finite, are
    /// negative or exceed [`crate::util::limits::MAX_TEXEL`]: always an error, at `at`, naming
    /// the file. The inner one is for a file that cannot be read, which the caller may
    /// pass over with a warning; the file is then still one of the scene's inputs if it
    /// exists, so that no output of the render may overwrite it.
    pub(crate) fn load_image(
        &mut self,
        path: &Path,
        linear: bool,
        scale: f32,
        at: &At,
    ) -> Result<Result<u32>> {
        let id = match self.read_image(path, linear) {
            Ok(id) => id,
            Err(e) => {
                if crate::util::input::regular_file(path).is_ok()
                    && !self.data.files.iter().any(|f| f == path)
                {
                    self.data.files.push(path.to_path_buf());
                }
                return Ok(Err(e));
            }
        };
        texels_bounded(&self.data.textures[id as usize], path, scale, at)?;
        Ok(Ok(id))
    }

    /// Texture `id` for use as a reflectance: texels above 1 are clamped to 1, as constant
    /// reflectances are (and as pbrt-v4 clamps a diffuse reflectance); a copy is made
    /// only when some texel exceeds 1.
    pub(crate) fn reflectance_texture(&mut self, id: u32) -> u32 {
        let t = &self.data.textures[id as usize];
        if t.texels.iter().all(|c| c.max_element() <= 1.0) {
            return id;
        }
        match self.map_texture(id, |c| c.min(Rgb::ONE)) {
            Tex::Image(clamped) => clamped,
            Tex::Const(_) => id,
        }
    }

    fn read_image(&mut self, path: &Path, linear: bool) -> Result<u32> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let name = format!(
            "texture {}",
            path.file_name()
                .unwrap_or(path.as_os_str())
                .to_string_lossy()
        );
        let texture = match ext.as_deref() {
            Some("exr") => {
                let cannot = |e| Error::input(path, None, format!("cannot read texture: {e}"));
                let (w, h) = crate::film::exr_dimensions(path).map_err(cannot)?;
                let px = (w as u64).saturating_mul(h as u64);
                self.data
                    .memory
                    .reserve(name, px.saturating_mul(12), 0, path)?;
                let f = crate::film::read_exr(path).map_err(cannot)?;
                Texture {
                    width: f.width,
                    height: f.height,
                    texels: f.pixels,
                }
            }
            Some("hdr") => {
                // Radiance RGBE is linear and unbounded: decoded as floats, not 8 bits.
                let memory = &mut self.data.memory;
                let img = crate::util::input::decode_image(path, "texture", |w, h, bpp| {
                    let px = w.saturating_mul(h);
                    memory.reserve(name, px.saturating_mul(12), px.saturating_mul(bpp), path)
                })?
                .into_rgb32f();
                Texture {
                    width: img.width() as usize,
                    height: img.height() as usize,
                    texels: img.pixels().map(|p| Rgb::new(p[0], p[1], p[2])).collect(),
                }
            }
            Some("pfm") => {
                let bytes = crate::util::input::read(path)?;
                let t = pfm(path, &bytes)?;
                self.data.memory.reserve(
                    name,
                    (t.texels.len() as u64).saturating_mul(12),
                    0,
                    path,
                )?;
                t
            }
            _ => {
                let id = self.data.texture(path)?;
                if linear {
                    if let Tex::Image(id) =
                        self.map_texture(id, |c| c.map(crate::film::linear_to_srgb))
                    {
                        return Ok(id);
                    }
                }
                return Ok(id);
            }
        };
        if texture.width == 0 || texture.height == 0 {
            return Err(Error::input(path, None, "texture is empty"));
        }
        self.data.files.push(path.to_path_buf());
        self.data.textures.push(texture);
        Ok((self.data.textures.len() - 1) as u32)
    }
}

/// Refuses a texture whose texels times `scale` are not finite, are negative or exceed
/// [`crate::util::limits::MAX_TEXEL`], at `at` (the scene element that reads `path`), naming
/// the file, the first such texel and how many there are.
pub(crate) fn texels_bounded(t: &Texture, path: &Path, scale: f32, at: &At) -> Result<()> {
    use crate::util::limits::{emission_ok, emission_rule, MAX_TEXEL};
    let bad = |c: &Rgb| !emission_ok(*c * scale, MAX_TEXEL);
    let Some(first) = t.texels.iter().position(bad) else {
        return Ok(());
    };
    let count = t.texels.iter().filter(|c| bad(c)).count();
    let c = t.texels[first];
    let value = if scale == 1.0 {
        format!("is {}", show(c))
    } else {
        format!("times scale {scale:e} is {}", show(c * scale))
    };
    let (x, y) = (first % t.width.max(1), first / t.width.max(1));
    let others = match count {
        1 => String::new(),
        n => format!(" ({n} texels are out of bounds)"),
    };
    Err(Error::input(
        &at.0,
        Some(at.1),
        format!(
            "image \"{}\": texel ({x}, {y}) {value}, which {}{others}",
            path.display(),
            emission_rule(MAX_TEXEL)
        ),
    ))
}

/// `[r, g, b]` with large and tiny channels in exponent form.
fn show(c: Rgb) -> String {
    let one = |x: f32| {
        if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    };
    format!("[{}, {}, {}]", one(c.x), one(c.y), one(c.z))
}

/// A Portable Float Map: `PF` (RGB) or `Pf` (grey), width, height and a scale whose sign
/// gives the byte order (negative: little-endian), then 32-bit floats, bottom row first.
pub fn pfm(path: &Path, bytes: &[u8]) -> Result<Texture> {
    let bad = |msg: &str| Error::input(path, None, format!("PFM: {msg}"));
    let mut pos = 0;
    let mut word = || -> Option<&[u8]> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        (pos > start).then(|| &bytes[start..pos])
    };
    let channels = match word() {
        Some(b"PF") => 3,
        Some(b"Pf") => 1,
        _ => return Err(bad("not a PFM file (no PF or Pf)")),
    };
    let mut number = |what: &str| -> Result<f64> {
        word()
            .and_then(|w| std::str::from_utf8(w).ok()?.parse().ok())
            .ok_or_else(|| bad(&format!("bad {what}")))
    };
    let (w, h, scale) = (number("width")?, number("height")?, number("scale")?);
    // One whitespace byte separates the header from the data.
    let data = bytes.get(pos + 1..).unwrap_or(&[]);
    let fits = |v: f64| v >= 1.0 && v.fract() == 0.0 && v <= 65_536.0;
    if !(fits(w) && fits(h) && scale.is_finite() && scale != 0.0) {
        return Err(bad(
            "width and height must be in 1..=65536 and the scale finite and non-zero",
        ));
    }
    let (w, h) = (w as usize, h as usize);
    let need = w * h * channels * 4;
    if data.len() < need {
        return Err(bad(&format!(
            "{need} bytes of data needed, {} present",
            data.len()
        )));
    }
    let little = scale < 0.0;
    let float = |k: usize| {
        let b = [
            data[4 * k],
            data[4 * k + 1],
            data[4 * k + 2],
            data[4 * k + 3],
        ];
        if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut texels = Vec::with_capacity(w * h);
    for row in 0..h {
        // Row 0 of the texture is the top; the file starts at the bottom.
        let src = h - 1 - row;
        for x in 0..w {
            let k = (src * w + x) * channels;
            texels.push(if channels == 3 {
                Rgb::new(float(k), float(k + 1), float(k + 2))
            } else {
                Rgb::splat(float(k))
            });
        }
    }
    Ok(Texture {
        width: w,
        height: h,
        texels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_rows_are_flipped_and_byte_order_follows_the_scale() {
        let mut b = b"PF\n1 2\n-1.0\n".to_vec();
        for v in [1f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            b.extend(v.to_le_bytes());
        }
        let t = pfm(Path::new("a.pfm"), &b).expect("pfm");
        assert_eq!(
            t.texels,
            vec![Rgb::new(4.0, 5.0, 6.0), Rgb::new(1.0, 2.0, 3.0)]
        );
        let e = pfm(Path::new("a.pfm"), &b[..20]).expect_err("short");
        assert!(e.to_string().contains("a.pfm"), "{e}");
    }
}
