//! Mutations of the scenes of other renderers: pbrt-v4, Mitsuba XML and PLY meshes.

use super::*;

pub(super) const PBRT_KEYS: &[&str] = &[
    "WorldBegin",
    "AttributeBegin",
    "AttributeEnd",
    "ReverseOrientation",
    "ObjectBegin \"o\"",
    "ObjectEnd",
    "ObjectInstance \"o\"",
    "Include \"scene.pbrt\"",
    "Include \"missing.pbrt\"",
    "Translate 1e38 1e38 1e38",
    "Scale 0 0 0",
    "Scale -1 1 1",
    "Rotate 90 0 0 0",
    "Transform [ 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 ]",
    "LookAt 0 0 0 0 0 0 0 1 0",
    "CoordSysTransform \"camera\"",
    "Camera \"perspective\" \"float fov\" [ 179.9 ]",
    "Film \"rgb\" \"integer xresolution\" [ 0 ]",
    "Sampler \"sobol\" \"integer pixelsamples\" [ -1 ]",
    "Integrator \"path\" \"integer maxdepth\" [ 0 ]",
    "Shape \"sphere\" \"float radius\" [ 1e30 ]",
    "Shape \"disk\" \"float innerradius\" [ 2 ]",
    "Shape \"plymesh\" \"string filename\" \"short_box.ply\"",
    "Shape \"plymesh\" \"string filename\" \"missing.ply\"",
    "Shape \"trianglemesh\" \"point3 P\" [ 0 0 0 1 0 0 ] \"integer indices\" [ 0 1 2 ]",
    "Shape \"bilinearmesh\" \"point3 P\" [ 0 0 0 1 0 0 0 1 0 1 1 0 ]",
    "AreaLightSource \"diffuse\" \"rgb L\" [ 1e39 1 1 ] \"float power\" [ 1e30 ]",
    "LightSource \"point\" \"blackbody I\" [ -5 ]",
    "LightSource \"spot\" \"float coneangle\" [ 0 ]",
    "LightSource \"distant\" \"point3 to\" [ 0 0 0 ]",
    "LightSource \"infinite\" \"rgb L\" [ 1 1 1 ]",
    "Material \"conductor\" \"spectrum eta\" \"metal-Au-eta\"",
    "Material \"interface\"",
    "MakeNamedMaterial \"m\" \"string type\" \"dielectric\"",
    "NamedMaterial \"m\"",
    "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.png\"",
    "Texture \"t\" \"spectrum\" \"scale\" \"texture tex\" \"t\"",
    "\"spectrum reflectance\" [ 400 1 300 2 ]",
    "\"bool twosided\" true",
    // Misspelt and misplaced statements: errors by default, warnings with --lenient.
    "Shpe \"sphere\"",
    "Materail \"diffuse\"",
    "\"float radiuss\" [ 1 ]",
    "\"string filenam\" \"short_box.ply\"",
    "\"texture reflectance\" \"undefined\"",
    "Shape \"blob\"",
    "Camera \"perspective\"",
    "ObjectBegin \"p\" ObjectInstance \"o\" ObjectEnd",
    "\u{feff}",
    "[",
    "]",
    "\"",
    "#",
];

/// A pbrt scene using every kind of statement the importer maps (besides the bundled box).
pub(super) const PBRT_SCENE: &str = "Scale -1 1 1\nLookAt 0 1 6.8  0 1 0  0 1 0\n\
Camera \"perspective\" \"float fov\" [ 30 ] \"float lensradius\" 0.01\n\
Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 6 ]\n\
Sampler \"sobol\" \"integer pixelsamples\" 2\nIntegrator \"path\" \"integer maxdepth\" 3\n\
WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.png\"\n\
Texture \"h\" \"spectrum\" \"scale\" \"texture tex\" \"t\" \"float scale\" 0.5\n\
MakeNamedMaterial \"m\" \"string type\" \"coateddiffuse\" \"texture reflectance\" \"h\"\n\
LightSource \"spot\" \"point3 from\" [0 1.9 0] \"point3 to\" [0 0 0] \"blackbody I\" 3000 \"float power\" 10\n\
LightSource \"point\" \"point3 from\" [0 1 0] \"rgb I\" [1 1 1]\n\
LightSource \"distant\" \"point3 from\" [0 1 1] \"point3 to\" [0 0 0]\n\
LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\n\
ObjectBegin \"o\"\nNamedMaterial \"m\"\nShape \"sphere\" \"float radius\" 0.2\nObjectEnd\n\
AttributeBegin\nTranslate 0.5 0.3 0\nObjectInstance \"o\"\nAttributeEnd\n\
AttributeBegin\nReverseOrientation\nAreaLightSource \"diffuse\" \"rgb L\" [4 4 4] \"float power\" 5\n\
Material \"diffuse\" \"rgb reflectance\" [0 0 0]\nTranslate 0 1.9 0\nRotate 90 1 0 0\n\
Shape \"disk\" \"float radius\" 0.2\nAttributeEnd\n\
Material \"conductor\" \"spectrum eta\" \"metal-Cu-eta\" \"spectrum k\" \"metal-Cu-k\" \"float roughness\" 0.1\n\
Shape \"bilinearmesh\" \"point3 P\" [-1 0 -1  1 0 -1  -1 0 1  1 0 1]\n\
Shape \"plymesh\" \"string filename\" \"tall_box.ply\"\n";

/// A directory with the bundled pbrt Cornell box, its PLY blocks and a texture.
pub(super) fn pbrt_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    for f in ["scene.pbrt", "short_box.ply", "tall_box.ply"] {
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), dir.join(f)).expect("copy");
    }
    std::fs::write(dir.join("tex.png"), png_bytes()).expect("png");
    dir
}

/// Fuzzes the scene importer of `dir/file`: the bundled scene and `scene` are the seeds
/// (both must load). The mutants are read from a copy, `dir/mutant`, so that an include of
/// `file` reads the original.
pub(super) fn fuzz_importer(
    name: &str,
    seed: u64,
    dir: PathBuf,
    (file, mutant): (&str, &str),
    scene: &str,
    keys: &'static [&'static str],
) {
    let path = dir.join(file);
    let bundled = std::fs::read(&path).expect("scene");
    let seeds = vec![bundled, scene.as_bytes().to_vec()];
    for s in &seeds {
        let text = String::from_utf8_lossy(s).into_owned();
        let r = Scene::load_str(&path, text, &Overrides::default());
        assert!(
            r.is_ok(),
            "seed does not load: {:?}",
            r.err().map(|e| e.to_string())
        );
    }
    let mutant = dir.join(mutant);
    fuzz(name, seed, seeds, keys, false, move |input| {
        judge_scene_text(&mutant, input, &dir)
    });
}

/// The pbrt importer under `--lenient`, where unknown names are skipped instead of refused.
#[test]
pub(super) fn pbrt_lenient_mutations() {
    let dir = pbrt_dir("mutation_pbrt_lenient");
    let path = dir.join("mutant.pbrt");
    let ov = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    let seeds = vec![PBRT_SCENE.as_bytes().to_vec()];
    fuzz("pbrt-lenient", 23, seeds, PBRT_KEYS, false, move |input| {
        judge_scene_text_with(&path, input, &dir, &ov)
    });
}

/// Every directive and every parameter name of [`PBRT_SCENE`] misspelt in turn: by default
/// an input error naming the file and the line, never a panic; with `--lenient` a scene
/// that loads (the statement skipped with a warning) or an input error.
#[test]
pub(super) fn pbrt_misspellings_are_input_errors_naming_the_line() {
    let dir = pbrt_dir("mutation_pbrt_misspelt");
    let path = dir.join("misspelt.pbrt");
    let lenient = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    let mut cases = 0;
    for (k, line) in PBRT_SCENE.lines().enumerate() {
        // The ends of the directive (the line's first word) and of each quoted
        // "type name", where a letter is added.
        let mut ends = vec![line.find(' ').unwrap_or(line.len())];
        let mut quotes = line.match_indices('"').map(|(i, _)| i);
        while let (Some(a), Some(b)) = (quotes.next(), quotes.next()) {
            if line[a + 1..b].contains(' ') {
                ends.push(b);
            }
        }
        for b in ends {
            let misspelt = format!("{}q{}", &line[..b], &line[b..]);
            let text: String = PBRT_SCENE
                .lines()
                .enumerate()
                .map(|(j, l)| if j == k { misspelt.clone() } else { l.to_string() } + "\n")
                .collect();
            let r = catch_unwind(AssertUnwindSafe(|| {
                Scene::load_str(&path, text.clone(), &Overrides::default())
            }));
            let err = match r {
                Ok(Err(e)) => e,
                Ok(Ok(_)) => panic!("misspelt line {} loaded: {misspelt}", k + 1),
                Err(_) => panic!("misspelt line {} panicked: {misspelt}", k + 1),
            };
            assert!(matches!(err, Error::Input { .. }), "{err}");
            let msg = err.to_string();
            assert!(
                msg.contains(&format!("misspelt.pbrt:{}", k + 1)),
                "line {}: {misspelt}: {msg}",
                k + 1
            );
            let r = catch_unwind(AssertUnwindSafe(|| {
                judge_scene(Scene::load_str(&path, text, &lenient), &dir)
            }));
            match r {
                Ok(Ok(_)) => {}
                Ok(Err(why)) => panic!("lenient, line {}: {misspelt}: {why}", k + 1),
                Err(_) => panic!("lenient, line {}: {misspelt}: panicked", k + 1),
            }
            cases += 1;
        }
    }
    assert!(cases > 40, "{cases} cases");
}

#[test]
pub(super) fn pbrt_mutations() {
    let dir = pbrt_dir("mutation_pbrt");
    fuzz_importer(
        "pbrt",
        21,
        dir,
        ("scene.pbrt", "mutant.pbrt"),
        PBRT_SCENE,
        PBRT_KEYS,
    );
}

pub(super) const MITSUBA_KEYS: &[&str] = &[
    "<default name=\"n\" value=\"1\"/>",
    "$n",
    "$missing",
    "<include filename=\"scene.xml\"/>",
    "<include filename=\"missing.xml\"/>",
    "<ref id=\"white\"/>",
    "<ref id=\"none\"/>",
    "<alias id=\"white\" as=\"w\"/>",
    "<translate x=\"1e38\" y=\"1e38\"/>",
    "<scale value=\"0\"/>",
    "<scale x=\"-1\"/>",
    "<rotate x=\"0\" angle=\"90\"/>",
    "<matrix value=\"0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\"/>",
    "<lookat origin=\"0 0 0\" target=\"0 0 0\"/>",
    "<float name=\"fov\" value=\"179.9\"/>",
    "<string name=\"fov_axis\" value=\"diagonal\"/>",
    "<integer name=\"width\" value=\"0\"/>",
    "<integer name=\"sample_count\" value=\"-1\"/>",
    "<integer name=\"max_depth\" value=\"0\"/>",
    "<shape type=\"sphere\"><float name=\"radius\" value=\"1e30\"/></shape>",
    "<shape type=\"ply\"><string name=\"filename\" value=\"../cornell_pbrt/tall_box.ply\"/></shape>",
    "<shape type=\"obj\"><string name=\"filename\" value=\"missing.obj\"/></shape>",
    "<boolean name=\"flip_normals\" value=\"true\"/>",
    "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1e39 1 1\"/></emitter>",
    "<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"0\"/></emitter>",
    "<emitter type=\"directional\"><vector name=\"direction\" x=\"0\"/></emitter>",
    "<emitter type=\"envmap\"><string name=\"filename\" value=\"tex.png\"/></emitter>",
    "<emitter type=\"constant\"/>",
    "<bsdf type=\"roughconductor\"><string name=\"material\" value=\"Au\"/></bsdf>",
    "<bsdf type=\"twosided\"></bsdf>",
    "<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"tex.png\"/></texture>",
    "<spectrum name=\"reflectance\" value=\"400:1, 300:2\"/>",
    "<srgb name=\"reflectance\" value=\"#zz\"/>",
    "<!DOCTYPE scene [<!ENTITY a \"aaaa\">]>",
    "&a;",
    "<",
    ">",
    "\"",
    "/>",
];

/// A Mitsuba 3 scene using every kind of element the importer maps (besides the bundled
/// box, which is in 0.6 spelling).
pub(super) const MITSUBA_SCENE: &str = r#"<scene version="3.0.0">
<default name="spp" value="2"/>
<integrator type="path"><integer name="max_depth" value="4"/></integrator>
<sensor type="thinlens"><float name="fov" value="30"/><string name="fov_axis" value="smaller"/>
<float name="aperture_radius" value="0.01"/><float name="focus_distance" value="6"/>
<transform name="to_world"><lookat origin="0, 1, 6.8" target="0, 1, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
<texture type="bitmap" id="t"><string name="filename" value="tex.png"/></texture>
<bsdf type="roughplastic" id="p"><ref name="diffuse_reflectance" id="t"/><float name="alpha" value="0.2"/></bsdf>
<emitter type="spot"><transform name="to_world"><lookat origin="0, 1.9, 0" target="0, 0, 0" up="1, 0, 0"/></transform>
<rgb name="intensity" value="3"/><float name="cutoff_angle" value="30"/></emitter>
<emitter type="point"><point name="position" x="0" y="1" z="0"/></emitter>
<emitter type="directional"><vector name="direction" x="0" y="-1" z="-1"/></emitter>
<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
<shape type="sphere"><point name="center" x="0.5" y="0.3" z="0"/><float name="radius" value="0.2"/><ref id="p"/></shape>
<shape type="disk"><transform name="to_world"><scale value="0.2"/><rotate x="1" angle="90"/><translate y="1.9"/></transform>
<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
<shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/></transform>
<bsdf type="roughconductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/><float name="alpha" value="0.1"/></bsdf></shape>
<shape type="cube"><transform name="to_world"><scale value="0.3"/></transform><bsdf type="dielectric"/></shape>
<shape type="ply"><string name="filename" value="tall_box.ply"/><boolean name="flip_normals" value="true"/></shape>
</scene>
"#;

/// A directory with the bundled Mitsuba Cornell box (its PLY blocks beside it, as the
/// scene's `../cornell_pbrt/` paths expect) and a texture.
pub(super) fn mitsuba_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    let (xml, ply) = (dir.join("cornell_mitsuba"), dir.join("cornell_pbrt"));
    std::fs::create_dir_all(&xml).expect("dir");
    std::fs::create_dir_all(&ply).expect("dir");
    for f in ["scene.xml", "materials.xml"] {
        std::fs::copy(repo().join("scenes/cornell_mitsuba").join(f), xml.join(f)).expect("copy");
    }
    for f in ["short_box.ply", "tall_box.ply"] {
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), ply.join(f)).expect("copy");
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), xml.join(f)).expect("copy");
    }
    std::fs::write(xml.join("tex.png"), png_bytes()).expect("png");
    xml
}

#[test]
pub(super) fn mitsuba_mutations() {
    let dir = mitsuba_dir("mutation_mitsuba");
    fuzz_importer(
        "mitsuba",
        23,
        dir,
        ("scene.xml", "mutant.xml"),
        MITSUBA_SCENE,
        MITSUBA_KEYS,
    );
}

#[test]
pub(super) fn ply_mutations() {
    let dir = pbrt_dir("mutation_ply");
    let scene = dir.join("scene.pbrt");
    let text = std::fs::read_to_string(&scene).expect("scene");
    let seeds = vec![
        std::fs::read(dir.join("short_box.ply")).expect("ascii ply"),
        std::fs::read(dir.join("tall_box.ply")).expect("binary ply"),
        String::from_utf8_lossy(&std::fs::read(dir.join("tall_box.ply")).expect("ply"))
            .replace("little", "big")
            .into_bytes(),
    ];
    let ply = dir.join("tall_box.ply");
    assert!(Scene::load_str(&scene, text.clone(), &Overrides::default()).is_ok());
    fuzz(
        "ply",
        22,
        seeds,
        &[
            "element vertex 4294967295",
            "property list uchar int vertex_indices",
            "property double nx",
            "format ascii 1.0",
            "end_header",
        ],
        true,
        move |input| {
            std::fs::write(&ply, input).map_err(|e| e.to_string())?;
            judge_scene(
                Scene::load_str(&scene, text.clone(), &Overrides::default()),
                &dir,
            )
        },
    );
}
