//! Scenes built in code (quads, triangles, point and directional lights), and the
//! Cornell box files for scenes written as text.

use super::repo;
use glam::{Vec2, Vec3};
use manylight::math::Rgb;
use manylight::scene::obj::{MeshData, TriShading};
use manylight::scene::{
    Camera, DirectionalSource, Material, PointLight, Scene, SceneParts, VplSettings,
};
use std::path::Path;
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

pub const CAMERA: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y = 19.5\nwidth = 16\nheight = 16\n";

pub fn cornell_obj(dir: &Path) {
    for f in ["CornellBox-Original.obj", "CornellBox-Original.mtl"] {
        std::fs::copy(repo().join("scenes/cornell_mcguire").join(f), dir.join(f)).expect("copy");
    }
}
