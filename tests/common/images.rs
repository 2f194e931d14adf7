//! Images for bit-identity checks (pixels and channels as bit patterns) and EXR files
//! written past the library's own checks (NaN pixels, arbitrary attributes).

use std::path::Path;
/// Writes `film` with the exr crate directly: `film::write_exr` refuses NaN and Inf pixels,
/// and readers must still be tested on files that hold them.
pub fn write_raw_exr(path: &Path, film: &manylight::film::Film) {
    write_raw_exr_with(path, film, &[]);
}

/// [`write_raw_exr`] with string attributes (e.g. a part's metadata).
pub fn write_raw_exr_with(path: &Path, film: &manylight::film::Film, meta: &[(String, String)]) {
    use exr::prelude::*;
    let mut attributes = LayerAttributes::default();
    for (k, v) in meta {
        attributes.other.insert(
            Text::from_slice_unchecked(k.as_bytes()),
            AttributeValue::Text(Text::from_slice_unchecked(v.as_bytes())),
        );
    }
    let w = film.width;
    let pixels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = film.pixels[pos.y() * w + pos.x()];
        (p.x, p.y, p.z)
    });
    let layer = Layer::new(
        (film.width, film.height),
        attributes,
        Encoding::FAST_LOSSLESS,
        pixels,
    );
    Image::from_layer(layer)
        .write()
        .to_file(path)
        .expect("write raw EXR");
}

/// The pixels of `f` as bits, for bit-identity checks.
pub fn bits(f: &manylight::film::Film) -> Vec<[u32; 3]> {
    f.pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

/// The bit patterns of `v`, for bit-identity checks of a channel.
pub fn channel_bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
