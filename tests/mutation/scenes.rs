//! Mutations of scene files and what they load: the scene TOML, OBJ, MTL and textures.

use super::*;

/// A small OBJ: a floor quad, an emissive quad above it and a textured triangle, with
/// normals and texture coordinates, two groups and a material library.
pub(super) const OBJ: &str = "mtllib m.mtl\n\
o floor\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n\
vn 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
usemtl white\nf 1/1/1 2/2/1 3/3/1 4/4/1\n\
o light\nv -0.2 1.9 -0.2\nv 0.2 1.9 -0.2\nv 0.2 1.9 0.2\nv -0.2 1.9 0.2\n\
usemtl light\nf 8 7 6 5\n\
g tri\nv 0 0.5 0\nv 0.5 0.5 0\nv 0 1 0\nusemtl red\nf -3//1 -2//1 -1//1\n";

pub(super) const MTL: &str = "newmtl white\nKd 0.7 0.7 0.7\nKs 0.1 0.1 0.1\nNs 10\n\
newmtl light\nKd 0 0 0\nKe 17 12 4\n\
newmtl red\nKd 0.6 0.1 0.1\nmap_Kd tex.png\n";

/// A 2×2 PNG texture.
pub(crate) fn png_bytes() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb([x as u8 * 200, y as u8 * 200, 50]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .expect("encode png");
    out.into_inner()
}

/// A scene using every key the scene file has.
pub(super) const SCENE_FULL: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
up = [0.0, 1.0, 0.0]\nfov_y = 19.5\nwidth = 16\nheight = 12\naperture = 0.01\n\
focus_distance = 6.0\nshutter = [0.0, 0.02]\n\n\
[[mesh]]\nfile = \"m.obj\"\nscale = 1.0\ntranslate = [0.0, 0.0, 0.0]\n\n\
[[mesh]]\nfile = \"m.obj\"\nscale = [1.0, 2.0, 1.0]\n\
[mesh.motion]\ntranslate = [0.0, 0.0, 0.25]\nrotate_axis = [0.0, 1.0, 0.0]\n\
rotate_angle = 30.0\npivot = [0.0, 0.0, 0.0]\nsteps = 4\n\n\
[[light]]\ntype = \"point\"\nposition = [0.0, 1.5, 0.0]\nintensity = [1.0, 1.0, 1.0]\n\n\
[[light]]\ntype = \"spot\"\nposition = [0.0, 1.5, 0.0]\ndirection = [0.0, -1.0, 0.0]\n\
intensity = [2.0, 2.0, 2.0]\ncone_angle = 40.0\nfalloff_start = 20.0\n\n\
[[light]]\ntype = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n\n\
[[light]]\ntype = \"environment\"\nradiance = [0.1, 0.2, 0.3]\nscale = 2.0\nrotation = 10.0\n\n\
[[medium]]\nsigma_a = 0.05\nsigma_s = 0.15\nbox = [[-1.0, 0.0, -1.0], [1.0, 2.0, 1.0]]\nsamples = 4\n\n\
[vpl]\ncount = 100\nmax_bounces = 2\nclamp = 20.0\nenv_count = 16\ndistribution = \"importance\"\nseed = 1\n";

pub(super) const SCENE_SKY: &str =
    "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
fov_y = 40\nwidth = 8\nheight = 8\n\n[[mesh]]\nfile = \"m.obj\"\n\n\
[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.3, 1.0, 0.2]\nturbidity = 3.0\n\
sky_scale = 1.0\nsun_scale = 1.0\nsun_irradiance = [100.0, 90.0, 80.0]\nsun_radius_scale = 2.0\n\n\
[vpl]\ncount = 10\nmax_bounces = 0\nseed = 7\n";

pub(super) const SCENE_KEYS: &[&str] = &[
    "[camera]",
    "[[mesh]]",
    "[[light]]",
    "[[medium]]",
    "[vpl]",
    "[mesh.motion]",
    "type = \"spot\"",
    "type = \"environment\"",
    "type = \"sun_sky\"",
    "type = \"point\"",
    "file = \"m.obj\"",
    "file = \"m.mtl\"",
    "file = \"env.exr\"",
    "file = \"\"",
    "file = \".\"",
    "scale = [0.0, 1.0, 1.0]",
    "scale = -1e-38",
    "width = 65536",
    "height = 65536",
    "count = 18446744073709551615",
    "steps = 129",
    "rotate_angle = 1e30",
    "position = [1e38, 1e38, 1e38]",
    "intensity = [3e38, 3e38, 3e38]",
    "translate = [3e38, 0.0, 0.0]",
    "cone_angle = 180.0",
    "bogus = 1",
    "shutter = [0.0, 1e-45]",
];

/// The Cornell box and the corpus of the `cargo fuzz` target, plus the scenes above.
pub(super) fn scene_seeds() -> Vec<Vec<u8>> {
    let mut seeds = vec![
        SCENE_FULL.as_bytes().to_vec(),
        SCENE_SKY.as_bytes().to_vec(),
    ];
    let cornell = std::fs::read_to_string(repo().join("scenes/cornell_mcguire/scene.toml"))
        .expect("cornell scene");
    seeds.push(
        cornell
            .replace("CornellBox-Original.obj", "m.obj")
            .replace("count = 10000", "count = 50")
            .into_bytes(),
    );
    if let Ok(dir) = std::fs::read_dir(repo().join("fuzz/corpus/scene_file")) {
        let mut files: Vec<PathBuf> = dir.filter_map(|e| Some(e.ok()?.path())).collect();
        files.sort();
        for f in files {
            if let Ok(t) = std::fs::read_to_string(&f) {
                // Meshes of the corpus point elsewhere; here they are the small OBJ.
                let t: String = t
                    .lines()
                    .map(|l| {
                        if l.starts_with("file") {
                            "file = \"m.obj\""
                        } else {
                            l
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("\n");
                seeds.push(t.into_bytes());
            }
        }
    }
    seeds
}

/// A scene directory: the small OBJ, its MTL and texture, and a scene file.
pub(super) fn scene_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("m.obj"), OBJ).expect("obj");
    std::fs::write(dir.join("m.mtl"), MTL).expect("mtl");
    std::fs::write(dir.join("tex.png"), png_bytes()).expect("png");
    dir
}

#[test]
pub(super) fn scene_file_mutations() {
    let dir = scene_dir("mutation_scene");
    let seeds = scene_seeds();
    for s in &seeds {
        let text = String::from_utf8_lossy(s).into_owned();
        let r = Scene::load_str(&dir.join("scene.toml"), text, &Overrides::default());
        assert!(
            r.is_ok(),
            "seed does not load: {:?}",
            r.err().map(|e| e.to_string())
        );
    }
    let path = dir.join("scene.toml");
    fuzz("scene_toml", 1, seeds, SCENE_KEYS, false, move |input| {
        judge_scene_text(&path, input, &dir)
    });
}

pub(super) const OBJ_KEYS: &[&str] = &[
    "v 0 0 0",
    "v nan 0 0",
    "v 1e38 1e38 1e38",
    "vn 0 0 0",
    "vn nan 1 0",
    "vt nan 0",
    "vt 1e39 -1e39",
    "f 1 2 3",
    "f 1 2",
    "f 1 1 1",
    "f -1 -2 -3",
    "f 0 0 0",
    "f 1/1/1 2/2/2 3/3/3 4/4/4 5/5/5 6/6/6",
    "f 18446744073709551616 1 2",
    "f -18446744073709551616 1 2",
    "f 4294967295 1 2",
    "f 1//99 2//99 3//99",
    "f 1/99 2/99 3/99",
    "usemtl light",
    "usemtl missing",
    "usemtl",
    "mtllib m.mtl",
    "mtllib missing.mtl",
    "mtllib ../m.mtl",
    "mtllib",
    "o x",
    "g",
    "s 1",
    "l 1 2",
    "p 1",
];

/// A scene that loads `m.obj` (placed with a scale, so normals are transformed too).
pub(super) const OBJ_SCENE: &str =
    "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
fov_y = 40\nwidth = 8\nheight = 8\n\n[[mesh]]\nfile = \"m.obj\"\nscale = [1.0, 2.0, -1.0]\n\
translate = [0.0, 1.0, 0.0]\n";

#[test]
pub(super) fn obj_mutations() {
    let dir = scene_dir("mutation_obj");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    let cornell = std::fs::read(repo().join("scenes/cornell_mcguire/CornellBox-Original.obj"))
        .expect("cornell obj");
    let cornell = String::from_utf8_lossy(&cornell).replace("CornellBox-Original.mtl", "m.mtl");
    let seeds = vec![OBJ.as_bytes().to_vec(), cornell.into_bytes()];
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let obj = dir.join("m.obj");
    fuzz("obj", 2, seeds, OBJ_KEYS, false, move |input| {
        std::fs::write(&obj, input).map_err(|e| e.to_string())?;
        judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
    });
}

pub(super) const MTL_KEYS: &[&str] = &[
    "newmtl white",
    "newmtl light",
    "newmtl",
    "Kd 1e39 0 0",
    "Kd nan nan nan",
    "Kd -1 0 0",
    "Kd 1",
    "Ke inf 1 1",
    "Ke 3e38 3e38 3e38",
    "Ks 0.5 0.5",
    "Ns nan",
    "Ns -1",
    "Ns 1e39",
    "map_Kd tex.png",
    "map_Kd m.obj",
    "map_Kd missing.png",
    "map_Kd",
    "map_Ke tex.png",
    "map_Ke  ",
    "map_Ke ../tex.png",
    "d 0.5",
    "illum 2",
];

#[test]
pub(super) fn mtl_mutations() {
    let dir = scene_dir("mutation_mtl");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    let cornell = std::fs::read(repo().join("scenes/cornell_mcguire/CornellBox-Original.mtl"))
        .expect("cornell mtl");
    let seeds = vec![MTL.as_bytes().to_vec(), cornell];
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let mtl = dir.join("m.mtl");
    fuzz("mtl", 3, seeds, MTL_KEYS, false, move |input| {
        std::fs::write(&mtl, input).map_err(|e| e.to_string())?;
        judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
    });
}

/// A texture (PNG decoder) and the textured emitter's sampling table.
#[test]
pub(super) fn texture_mutations() {
    let dir = scene_dir("mutation_texture");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    std::fs::write(
        dir.join("m.mtl"),
        MTL.replace("Ke 17 12 4", "Ke 17 12 4\nmap_Ke tex.png"),
    )
    .expect("mtl");
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let tex = dir.join("tex.png");
    fuzz(
        "png_texture",
        4,
        vec![png_bytes()],
        &[],
        true,
        move |input| {
            std::fs::write(&tex, input).map_err(|e| e.to_string())?;
            judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
        },
    );
}
