//! In-process renders through the library's one road: [`inputs`] prepares a scene's
//! inputs as every command does, [`solve`] runs a method over them, [`Prepared`] keeps a
//! scene with its backend and VPLs for several renders.

use super::{fast_backend, repo};
use manylight::scene::Scene;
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
