//! The method table: every method parses no flags to its defaults (and its knob, contenders
//! and tolerance are consistent), flags of other methods are refused, and a new method
//! plugs in through a table line alone (a toy one, defined here, reaches the command-line
//! parser, the flag check, the renderer, the sweep, the hard cases and the equal-time plan
//! without touching the library).

use crate::common::*;
use clap::{Arg, Command};
use indicatif::ProgressBar;
use manylight::film::Film;
use manylight::math::Rgb;
use manylight::solver::brute::BruteForce;
use manylight::solver::method::args;
use manylight::solver::{
    Apply, Contender, Flags, Frame, Grows, Knob, Method, MethodParser, Settings, Solver,
    SolverStats, Table, METHODS,
};

/// Every method of the table: no flags parse to its defaults (clap's defaults are read
/// from the settings' own), its knob accepts its sweep values, its contenders are its own
/// settings, and its tolerance is a real bound; names are unique.
#[test]
fn every_method_parses_no_flags_to_its_defaults() {
    let matches = manylight::solver::TABLE
        .augment(Command::new("x"))
        .try_get_matches_from(["x"])
        .expect("no flags parse");
    for m in METHODS {
        let defaults = (m.defaults)();
        assert_eq!(defaults.method(), *m, "{m}: defaults name another method");
        let parsed = manylight::solver::TABLE
            .settings(&matches, m)
            .unwrap_or_else(|e| panic!("{m}: {e}"));
        assert_eq!(
            parsed.to_json(),
            defaults.to_json(),
            "{m}: flag defaults differ"
        );
        if let Some(k) = &m.knob {
            assert!(k.defaults.iter().all(|&v| (k.valid)(v)), "{m}");
        }
        for c in m.contenders {
            assert_eq!((c.settings)().method(), *m, "{m} {}", c.variant);
        }
        assert!(m.tolerance > 0.0 && m.tolerance < 1.0, "{m}");
    }
    let names = manylight::solver::TABLE.names();
    for (i, n) in names.iter().enumerate() {
        assert!(!names[i + 1..].contains(n), "{n} twice in the table");
    }
}

/// The toy: brute force times a gain.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
struct Toy {
    gain: f32,
}

#[derive(clap::Args, Debug)]
#[command(next_help_heading = "Toy")]
struct ToyArgs {
    /// Scales brute force's image.
    #[arg(long, default_value_t = 1.0)]
    toy_gain: f32,
}

static TOY_FLAGS: Flags = Flags::of::<ToyArgs>();

static TOY: Method = Method {
    name: "toy",
    about: "Brute force times a gain (a test of the method table)",
    flags: &[&TOY_FLAGS],
    defaults: || Box::new(Toy { gain: 1.0 }),
    from_args: |m| {
        let a: ToyArgs = args(m)?;
        if !(a.toy_gain.is_finite() && a.toy_gain >= 0.0) {
            return Err(format!(
                "--toy-gain must be finite and >= 0, got {}",
                a.toy_gain
            ));
        }
        Ok(Box::new(Toy { gain: a.toy_gain }))
    },
    tolerance: 1e-6,
    contenders: &[Contender {
        variant: "",
        vpls: 5000,
        spp: 1,
        grows: Grows::Spp,
        clamp: None,
        guess: 1.0,
        settings: || Box::new(Toy { gain: 1.0 }),
    }],
    knob: Some(Knob {
        name: "gain",
        flags: &["toy-gain"],
        defaults: &[0.5, 2.0],
        apply: Apply::Settings,
        valid: |v| v >= 0.0,
        rule: ">= 0",
    }),
};

impl Settings for Toy {
    fn method(&self) -> &'static Method {
        &TOY
    }
    fn solver(&self) -> Box<dyn Solver> {
        Box::new(*self)
    }
    fn set_knob(&mut self, value: f64) {
        self.gain = value as f32;
    }
}

impl Solver for Toy {
    fn name(&self) -> &'static str {
        "toy"
    }
    fn render(&self, frame: &Frame<'_>, film: &mut Film) -> SolverStats {
        let stats = BruteForce::default().render(frame, film);
        for p in &mut film.pixels {
            *p *= self.gain;
        }
        stats
    }
}

static TOY_TABLE: &[&Method] = &[&BRUTE, &TOY];

fn command(table: Table) -> Command {
    table.augment(
        Command::new("toy-render").arg(
            Arg::new("method")
                .long("method")
                .value_parser(MethodParser(table)),
        ),
    )
}

#[test]
fn a_method_added_by_a_table_line_parses_renders_and_sweeps() {
    let table = Table(TOY_TABLE);
    let m = command(table)
        .try_get_matches_from(["x", "--method", "toy", "--toy-gain", "2"])
        .expect("parses");
    let method = *m.get_one::<&'static Method>("method").expect("method");
    assert_eq!(method.name, "toy");
    let settings = table.settings(&m, method).expect("settings");
    assert_eq!(settings.to_json(), serde_json::json!({ "gain": 2.0 }));

    // Its flag is refused with another method, and its own validation runs.
    let m = command(table)
        .try_get_matches_from(["x", "--method", "brute", "--toy-gain", "2"])
        .expect("parses");
    let err = table.settings(&m, &BRUTE).expect_err("refused");
    assert!(err.contains("--toy-gain") && err.contains("toy"), "{err}");
    let m = command(table)
        .try_get_matches_from(["x", "--toy-gain=-1"])
        .expect("parses");
    assert!(table.settings(&m, &TOY).is_err());
    assert!(command(table)
        .try_get_matches_from(["x", "--method", "nope"])
        .is_err());

    // It renders: twice brute force's image, on the same gather points and lights.
    let scene = closed_box(0.5, Rgb::splat(4.0), 0.3).build(
        camera(glam::Vec3::new(0.0, 0.0, 0.9), glam::Vec3::ZERO, 12, 10),
        vpl(200, 1, 3),
    );
    let p = Prepared::new(scene);
    let g = p.inputs(1);
    let pb = ProgressBar::hidden();
    let brute = p.exact(&g);
    let toy = p.solve(&g, settings.as_ref());
    assert!(brute.mean().length() > 0.0);
    for (a, b) in toy.pixels.iter().zip(&brute.pixels) {
        assert_eq!(*a, *b * 2.0);
    }

    // The sweep visits its knob's values.
    let runs = manylight::sweep::plan(&[&TOY], &[]).expect("plan");
    assert_eq!(runs.len(), 2);
    let shared = manylight::sweep::Shared {
        inputs: &g,
        settings: &[],
    };
    let out = manylight::sweep::execute(
        &shared,
        &runs,
        Some(brute.clone()),
        1,
        manylight::sweep::Metric::MeanRelError,
        &pb,
        |_, _| Ok(()),
    )
    .expect("sweep");
    let errors: Vec<f64> = out
        .results
        .iter()
        .map(|r| r.metrics.mean_rel_error)
        .collect();
    // Gains 0.5 and 2 are 50% and 100% off wherever the image is lit.
    assert!(errors[0] > 0.3 && errors[0] <= 0.5 + 1e-6, "{errors:?}");
    assert!(errors[1] > 0.6 && errors[1] <= 1.0 + 1e-6, "{errors:?}");
}

/// The toy's table line is all the hard cases and the equal-time benchmark need: it is
/// judged by its own tolerance against brute force, and its contender grows its spp.
#[test]
fn a_method_added_by_a_table_line_survives_the_hard_cases_and_plans_equal_time() {
    crate::hard_cases::all(TOY_TABLE);
    let entry = manylight::bench::equal_time::Entry::Method(&TOY, &TOY.contenders[0]);
    assert_eq!(entry.label(), "toy");
    let plan = entry.plan(3.0);
    assert_eq!((plan.spp, plan.vpls), (3, 5000));
    assert_eq!(
        plan.settings.map(|s| s.to_json()),
        Some(serde_json::json!({ "gain": 1.0 }))
    );
}
