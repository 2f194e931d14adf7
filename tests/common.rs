//! Helpers shared by the integration tests: scenes built in code, backend lists.

use glam::{Vec2, Vec3};
use manylight::math::Rgb;
use manylight::scene::obj::{MeshData, TriShading};
use manylight::scene::{
    Camera, DirectionalSource, Material, PointLight, Scene, SceneParts, VplSettings,
};
use manylight::visibility::{embree_available, BackendKind};
use std::path::{Path, PathBuf};

pub use manylight::solver::brute::METHOD as BRUTE;
pub use manylight::solver::lightcuts::METHOD as LIGHTCUTS;
pub use manylight::solver::lightslice::METHOD as LIGHTSLICE;
pub use manylight::solver::mdlc::METHOD as MDLC;
pub use manylight::solver::mrcs::METHOD as MRCS;

/// The inputs of `scene` on `vis` over `lights`, one gather point per camera sample at
/// `spp` (drawn from `seed`): [`manylight::solver::prepare`], as every command makes them.
pub fn inputs<'a>(
    scene: &'a Scene,
    vis: &'a dyn manylight::visibility::Visibility,
    lights: manylight::light::LightSet,
    spp: usize,
    seed: u64,
) -> manylight::solver::Inputs<'a> {
    let mut how = manylight::solver::Prepare::new(scene);
    how.spp = spp;
    how.seed = seed;
    how.vpls = manylight::solver::VplSource::Given(lights);
    manylight::solver::prepare(scene, manylight::solver::Backend::Shared(vis), how).expect("inputs")
}

/// `settings`' image over `inputs`, the whole image: the film and the solver's figures.
pub fn solve(
    inputs: &manylight::solver::Inputs<'_>,
    settings: &dyn manylight::solver::Settings,
) -> manylight::solver::Solved {
    manylight::solver::solve(inputs, settings, None, &indicatif::ProgressBar::hidden())
}

/// `method` at its defaults over `lights`, one gather point per camera sample at `spp`
/// (drawn from `seed`) on `vis`: the film and the gather points.
pub fn solve_defaults(
    scene: &Scene,
    vis: &dyn manylight::visibility::Visibility,
    lights: &manylight::light::LightSet,
    method: &'static manylight::solver::Method,
    spp: usize,
    seed: u64,
) -> (manylight::film::Film, manylight::gather::GatherBuffer) {
    let i = inputs(scene, vis, lights.clone(), spp, seed);
    let film = solve(&i, (method.defaults)().as_ref()).film;
    (film, i.gather)
}

/// The backends this build can test (Embree only when built with it).
pub fn backends() -> Vec<BackendKind> {
    let mut v = vec![BackendKind::Bvh, BackendKind::Exhaustive];
    if embree_available() {
        v.insert(0, BackendKind::Embree);
    } else {
        eprintln!("note: built without Embree; Embree cases skipped");
    }
    v
}

/// The fastest backend of this build.
pub fn fast_backend() -> BackendKind {
    BackendKind::default_available()
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn data(name: &str) -> PathBuf {
    repo().join("tests/data").join(name)
}

/// Builds scenes out of quads and triangles in code.
pub struct SceneBuilder {
    data: MeshData,
    points: Vec<PointLight>,
    dirs: Vec<DirectionalSource>,
}

impl SceneBuilder {
    pub fn new() -> Self {
        SceneBuilder {
            data: MeshData::default(),
            points: Vec::new(),
            dirs: Vec::new(),
        }
    }

    pub fn material(&mut self, kd: Rgb, ke: Rgb) -> u32 {
        let mut m = Material::default_named("m");
        m.kd = kd;
        m.ke = ke;
        self.data.materials.push(m);
        (self.data.materials.len() - 1) as u32
    }

    /// Lambert `kd` plus normalised Phong `ks` with exponent `ns`.
    pub fn phong(&mut self, kd: Rgb, ks: Rgb, ns: f32) -> u32 {
        let mut m = Material::default_named("phong");
        m.kd = kd;
        m.ks = ks;
        m.ns = ns;
        self.data.materials.push(m);
        (self.data.materials.len() - 1) as u32
    }

    pub fn tri(&mut self, a: Vec3, b: Vec3, c: Vec3, material: u32) {
        let i = self.data.positions.len() as u32;
        self.data.positions.extend([a, b, c]);
        self.data.indices.push([i, i + 1, i + 2]);
        self.data.shading.push(TriShading {
            material,
            normals: None,
            uvs: [Vec2::ZERO; 3],
        });
    }

    /// A triangle with vertex normals `n` (smooth shading), each normalised here.
    pub fn tri_smooth(&mut self, p: [Vec3; 3], n: [Vec3; 3], material: u32) {
        let i = self.data.positions.len() as u32;
        self.data.positions.extend(p);
        self.data.indices.push([i, i + 1, i + 2]);
        self.data.shading.push(TriShading {
            material,
            normals: Some(n.map(Vec3::normalize)),
            uvs: [Vec2::ZERO; 3],
        });
    }

    /// Quad `a b c d` (counter-clockwise seen from the front), two triangles.
    pub fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3, material: u32) {
        self.tri(a, b, c, material);
        self.tri(a, c, d, material);
    }

    pub fn point(&mut self, position: Vec3, intensity: Rgb) {
        self.points.push(PointLight {
            position,
            intensity,
        });
    }

    pub fn directional(&mut self, direction: Vec3, irradiance: Rgb) {
        self.dirs.push(DirectionalSource {
            direction: direction.normalize(),
            irradiance,
        });
    }

    /// The parts of the scene built so far, to add to before [`Scene::assemble`].
    pub fn parts(self, camera: Camera, vpl: VplSettings) -> SceneParts {
        SceneParts {
            point_lights: self.points,
            directional: self.dirs,
            ..SceneParts::new(Path::new("<test>").to_path_buf(), camera, self.data, vpl)
        }
    }

    pub fn build(self, camera: Camera, vpl: VplSettings) -> Scene {
        Scene::assemble(self.parts(camera, vpl))
    }
}

pub fn vpl(count: usize, max_bounces: u32, seed: u64) -> VplSettings {
    VplSettings {
        count,
        max_bounces,
        clamp: None,
        seed,
        distribution: Default::default(),
    }
}

/// A closed axis-aligned box `[-1,1]³` whose faces point inwards, albedo `rho`, with an
/// emissive square of half-size `s` just below the ceiling, facing down.
pub fn closed_box(rho: f32, radiance: Rgb, s: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let wall = b.material(Rgb::splat(rho), Rgb::ZERO);
    // The emitter reflects like the walls, so every surface has albedo `rho`.
    let light = b.material(Rgb::splat(rho), radiance);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    // Floor (normal +y), ceiling (-y), walls facing inwards.
    b.quad(
        p(-1., -1., -1.),
        p(-1., -1., 1.),
        p(1., -1., 1.),
        p(1., -1., -1.),
        wall,
    );
    b.quad(
        p(-1., 1., -1.),
        p(1., 1., -1.),
        p(1., 1., 1.),
        p(-1., 1., 1.),
        wall,
    );
    b.quad(
        p(-1., -1., -1.),
        p(1., -1., -1.),
        p(1., 1., -1.),
        p(-1., 1., -1.),
        wall,
    );
    b.quad(
        p(-1., -1., 1.),
        p(-1., 1., 1.),
        p(1., 1., 1.),
        p(1., -1., 1.),
        wall,
    );
    b.quad(
        p(-1., -1., -1.),
        p(-1., 1., -1.),
        p(-1., 1., 1.),
        p(-1., -1., 1.),
        wall,
    );
    b.quad(
        p(1., -1., -1.),
        p(1., -1., 1.),
        p(1., 1., 1.),
        p(1., 1., -1.),
        wall,
    );
    let y = 0.99;
    b.quad(p(-s, y, -s), p(s, y, -s), p(s, y, s), p(-s, y, s), light);
    b
}

pub fn camera(pos: Vec3, target: Vec3, w: usize, h: usize) -> Camera {
    Camera::new(pos, target, Vec3::Y, 40.0, w, h).expect("valid camera")
}

/// Runs a command that must succeed, failing the test with its stderr otherwise.
pub trait RunOk {
    fn run_ok(&mut self) -> std::process::Output;
}

impl RunOk for std::process::Command {
    fn run_ok(&mut self) -> std::process::Output {
        let res = self.output().expect("run");
        assert!(
            res.status.success(),
            "{}",
            String::from_utf8_lossy(&res.stderr)
        );
        res
    }
}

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

/// Runs `f` on a fresh rayon pool of `threads` workers.
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

/// Runs `f` on one and on two worker threads, asserts both give the same result (compare
/// bit patterns, not floats, where bit identity is meant) and returns it.
pub fn same_on_one_and_two_threads<T: PartialEq + std::fmt::Debug + Send>(
    what: &str,
    f: impl Fn() -> T + Send + Sync,
) -> T {
    let one = on_threads(1, &f);
    let two = on_threads(2, &f);
    assert!(one == two, "{what}: 1 and 2 threads differ");
    one
}

/// A scene with its backend (the fast one) and generated VPLs, for in-process solver tests.
pub struct Prepared {
    pub scene: Scene,
    pub vis: Box<dyn manylight::visibility::Visibility>,
    pub lights: manylight::light::LightSet,
}

impl Prepared {
    pub fn new(scene: Scene) -> Prepared {
        let vis =
            manylight::solver::inputs::build_backend(&scene, fast_backend()).expect("backend");
        let (lights, _, _) = manylight::solver::inputs::lights(
            &scene,
            vis.as_ref(),
            manylight::solver::VplSource::Generate,
        )
        .expect("lights");
        Prepared { scene, vis, lights }
    }

    /// The bundled Cornell box at `size`² with about `vpls` VPLs.
    pub fn cornell(size: usize, vpls: usize) -> Prepared {
        let ov = manylight::scene::Overrides {
            width: Some(size),
            height: Some(size),
            vpls: Some(vpls),
            ..Default::default()
        };
        let path = repo().join("scenes/cornell_mcguire/scene.toml");
        Prepared::new(Scene::load(&path, &ov).expect("scene"))
    }

    /// The inputs at `spp` samples per pixel (seed 1).
    pub fn inputs(&self, spp: usize) -> manylight::solver::Inputs<'_> {
        inputs(&self.scene, self.vis.as_ref(), self.lights.clone(), spp, 1)
    }

    /// `settings`' image over `inputs`.
    pub fn solve(
        &self,
        inputs: &manylight::solver::Inputs<'_>,
        settings: &dyn manylight::solver::Settings,
    ) -> manylight::film::Film {
        solve(inputs, settings).film
    }

    /// The exact sum (brute force) over `inputs`.
    pub fn exact(&self, inputs: &manylight::solver::Inputs<'_>) -> manylight::film::Film {
        self.solve(inputs, &manylight::solver::brute::BruteForce::default())
    }
}

/// The `manylight` binary of this build, as a command to run.
pub(crate) fn manylight() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_manylight"))
}

/// A fresh directory under the target dir for one test.
pub(crate) fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

pub(crate) const CAMERA: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y = 19.5\nwidth = 16\nheight = 16\n";

pub(crate) fn cornell_obj(dir: &Path) {
    for f in ["CornellBox-Original.obj", "CornellBox-Original.mtl"] {
        std::fs::copy(repo().join("scenes/cornell_mcguire").join(f), dir.join(f)).expect("copy");
    }
}

/// The pixels of `f` as bits, for bit-identity checks.
pub(crate) fn bits(f: &manylight::film::Film) -> Vec<[u32; 3]> {
    f.pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

/// Runs `render` on `scene_text` and checks the failure: exit 2, one line naming
/// `names_file` (and `line` when given), no panic, no output file.
pub(crate) fn expect_input_error(
    test: &str,
    scene_text: &str,
    names_file: &str,
    line: Option<usize>,
    extra: &[&str],
) {
    expect_input_error_with(test, &|_| {}, scene_text, names_file, line, extra);
}

/// [`expect_input_error`] after `setup` has changed the scene directory (it holds the
/// Cornell box OBJ/MTL when `setup` runs).
pub(crate) fn expect_input_error_with(
    test: &str,
    setup: &dyn Fn(&Path),
    scene_text: &str,
    names_file: &str,
    line: Option<usize>,
    extra: &[&str],
) {
    let dir = scratch(test);
    cornell_obj(&dir);
    setup(&dir);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text).expect("write scene");
    let out = dir.join("out.exr");
    let res = manylight()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(
        res.status.code(),
        Some(2),
        "{test}: exit code; stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{test}: panicked: {stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("manylight: note:"))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "{test}: expected one error line, got: {stderr}"
    );
    assert!(
        lines[0].contains(names_file),
        "{test}: error does not name {names_file}: {stderr}"
    );
    if let Some(l) = line {
        assert!(
            lines[0].contains(&format!("{names_file}:{l}:")),
            "{test}: error does not give line {l}: {stderr}"
        );
    }
    assert!(!out.exists(), "{test}: output written despite the error");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{test}: temporary files left behind");
}

/// Runs `render` (a command-line render given its `--threads` value, returning the image
/// and anything else it read) with 1 and with 2 threads, asserts the images are bit for
/// bit the same and returns both results, the 1-thread one first.
pub(crate) fn cli_same_on_one_and_two_threads<T>(
    what: &str,
    render: impl Fn(&str) -> (manylight::film::Film, T),
) -> ((manylight::film::Film, T), (manylight::film::Film, T)) {
    let one = render("1");
    let two = render("2");
    assert_eq!(bits(&one.0), bits(&two.0), "{what}: 1 vs 2 threads differ");
    (one, two)
}

/// The bit patterns of `v`, for bit-identity checks of a channel.
pub(crate) fn channel_bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
