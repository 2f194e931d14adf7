//! The methods as data: one [`Method`] per many-light method, listed once in
//! [`super::METHODS`].
//!
//! A method owns everything the rest of the program asks of it: its name, its command-line
//! flags (clap argument groups, flattened into `render` and `sweep` under their own help
//! headings), their validation into [`Settings`] (defaults = the paper's values), its
//! memory estimate, its sweep knob and its [`Solver`]. The command line, the sweep and the
//! memory check read the table and never name a method (the shape of pbrt-v4's
//! `Integrator::Create`, where each integrator reads its own parameters).

use super::cut::spot::SpotMode;
use super::Solver;
use clap::parser::ValueSource;
use clap::{ArgMatches, Command, FromArgMatches};
use std::fmt;

/// A group of command-line flags (a clap `Args` type). Methods that share flags (the cut
/// methods' `--error`, the matrix methods' `--columns`) list the same group.
pub struct Flags {
    /// Adds the group's arguments (and its help heading) to a command.
    pub augment: fn(Command) -> Command,
}

impl Flags {
    /// The group of the clap `Args` type `A`.
    pub const fn of<A: clap::Args>() -> Flags {
        Flags {
            augment: A::augment_args,
        }
    }

    /// The ids and long names of the group's flags.
    pub fn names(&self) -> Vec<(String, String)> {
        (self.augment)(Command::new("flags"))
            .get_arguments()
            .filter_map(|a| Some((a.get_id().to_string(), a.get_long()?.to_string())))
            .collect()
    }
}

/// How a knob value changes a sweep's run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Apply {
    /// Sets the method's knob ([`Settings::set_knob`]).
    Settings,
    /// Renders a stratified fraction of the VPLs (`sweep::subsample`).
    LightFraction,
}

/// A method's accuracy knob, the parameter `manylight sweep` varies.
#[derive(Clone, Copy, Debug)]
pub struct Knob {
    /// Column `parameter_name` of the results, e.g. `error`.
    pub name: &'static str,
    /// The long flags (without `--`) whose values the knob replaces: `--target-error`,
    /// which chooses the knob, refuses them.
    pub flags: &'static [&'static str],
    /// Values a sweep visits unless told otherwise, from the least to the most accurate
    /// where that order exists.
    pub defaults: &'static [f64],
    pub apply: Apply,
    /// Whether a value is allowed, and the rule in words for the error message.
    pub valid: fn(f64) -> bool,
    pub rule: &'static str,
}

/// One many-light method: a line of [`super::METHODS`].
pub struct Method {
    /// The `--method` value.
    pub name: &'static str,
    /// One line for `--help`.
    pub about: &'static str,
    /// The flag groups it reads; every other method's flags are refused with it.
    pub flags: &'static [&'static Flags],
    /// The paper's settings.
    pub defaults: fn() -> Box<dyn Settings>,
    /// Settings from parsed flags (absent ones keep their defaults), validated; the error
    /// names the flag.
    pub from_args: fn(&ArgMatches) -> Result<Box<dyn Settings>, String>,
    pub knob: Option<Knob>,
    /// How far its image mean may be from the exact sum's on the same lights in the hard
    /// cases (relative, per channel): the method's promise, stated once.
    pub tolerance: f64,
    /// Its rows of the equal-time benchmark ([`crate::bench::equal_time`]).
    pub contenders: &'static [Contender],
}

/// How a method's settings grow with the one scale `s` of the equal-time benchmark: at
/// `s = 1` the method renders `vpls` VPLs at `spp` samples per pixel with `settings`;
/// below 1 the VPL count shrinks in proportion (at least 2000), above 1 what
/// [`Grows`] names grows in proportion.
#[derive(Clone, Copy, Debug)]
pub struct Contender {
    /// Shown after the method's name in tables (`""` for the method's own settings).
    pub variant: &'static str,
    pub vpls: usize,
    pub spp: usize,
    pub grows: Grows,
    /// A clamp on the geometric term (`[vpl] clamp`).
    pub clamp: Option<f32>,
    /// The scale guessed to take 5 s on two cores (the benchmark's first pilot).
    pub guess: f64,
    /// The settings at `s = 1`.
    pub settings: fn() -> Box<dyn Settings>,
}

/// What grows with a [`Contender`]'s scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grows {
    /// Samples per pixel, above scale 1.
    Spp,
    /// The method's knob ([`Settings::set_knob`]) from this value at scale 1, above it.
    Knob(f64),
    /// The VPL count at every scale, without the 2000-VPL floor (brute force).
    Vpls,
}

impl fmt::Debug for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Method {
    fn eq(&self, other: &Method) -> bool {
        self.name == other.name
    }
}

impl Eq for Method {}

/// What a settings type gets from being serialisable and cloneable (a blanket impl: no
/// method writes these).
pub trait SettingsData {
    /// The settings as JSON (the stats file and the partial images' configuration).
    fn to_json(&self) -> serde_json::Value;
    fn boxed(&self) -> Box<dyn Settings>;
}

impl<T: Settings + serde::Serialize + Clone + 'static> SettingsData for T {
    fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    fn boxed(&self) -> Box<dyn Settings> {
        Box::new(self.clone())
    }
}

/// A method's validated settings: they know their method and build its solver.
pub trait Settings: SettingsData + fmt::Debug + Send + Sync {
    fn method(&self) -> &'static Method;
    fn solver(&self) -> Box<dyn Solver>;
    /// Bytes of the method's own structures over `lights` VPLs and `points` gather points
    /// (checked by [`crate::util::memory::check`] before a render starts).
    fn memory(&self, _lights: u64, _points: u64) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
    /// Sets the accuracy knob to `value` (one [`Knob::valid`] accepts).
    fn set_knob(&mut self, _value: f64) {}
    /// The per-pixel images the solver reports in [`super::SolverStats::images`], with
    /// the value a false-colour PNG maps to full scale.
    fn images(&self) -> Vec<(&'static str, f32)> {
        Vec::new()
    }
    /// Whether the method's structures depend on every gather point of the image (rows,
    /// slices, clusters), so that a render of a subset of the pixels is not the same
    /// render there ([`crate::render::target`]'s pilot renders the whole image for these).
    fn global_structures(&self) -> bool {
        false
    }
    /// How the spot lights' direct light is summed when `--spot-error` is not given:
    /// [`super::spot_cut`] at the Lightcuts paper's 2% threshold.
    fn default_spot(&self) -> SpotMode {
        super::spot_cut(0.02)
    }
}

impl Clone for Box<dyn Settings> {
    fn clone(&self) -> Self {
        self.boxed()
    }
}

/// Reads the clap `Args` type `A` out of `m` (absent flags keep their defaults).
pub fn args<A: FromArgMatches>(m: &ArgMatches) -> Result<A, String> {
    A::from_arg_matches(m).map_err(|e| e.to_string())
}

/// A table of methods: [`super::METHODS`], or another in tests.
#[derive(Clone, Copy, Debug)]
pub struct Table(pub &'static [&'static Method]);

impl Table {
    /// The method called `name`.
    pub fn get(self, name: &str) -> Option<&'static Method> {
        self.0.iter().copied().find(|m| m.name == name)
    }

    pub fn names(self) -> Vec<&'static str> {
        self.0.iter().map(|m| m.name).collect()
    }

    /// Every flag group once, in table order.
    pub fn groups(self) -> Vec<&'static Flags> {
        let mut out: Vec<&'static Flags> = Vec::new();
        for g in self.0.iter().flat_map(|m| m.flags.iter().copied()) {
            if !out.iter().any(|&h| std::ptr::eq(h, g)) {
                out.push(g);
            }
        }
        out
    }

    /// Adds every method's flags to `cmd`.
    pub fn augment(self, cmd: Command) -> Command {
        self.groups().iter().fold(cmd, |c, g| (g.augment)(c))
    }

    /// Refuses flags given on the command line that none of `methods` reads, naming the
    /// methods that do.
    pub fn check_flags(self, m: &ArgMatches, methods: &[&'static Method]) -> Result<(), String> {
        for g in self.groups() {
            if methods
                .iter()
                .any(|x| x.flags.iter().any(|&h| std::ptr::eq(h, g)))
            {
                continue;
            }
            for (id, long) in g.names() {
                if m.try_get_raw(&id).is_ok_and(|v| v.is_some())
                    && m.value_source(&id) == Some(ValueSource::CommandLine)
                {
                    let owners: Vec<&str> = self
                        .0
                        .iter()
                        .filter(|x| x.flags.iter().any(|&h| std::ptr::eq(h, g)))
                        .map(|x| x.name)
                        .collect();
                    let used: Vec<&str> = methods.iter().map(|x| x.name).collect();
                    return Err(format!(
                        "--{long} is a flag of {}, not of {}",
                        owners.join(" and "),
                        used.join(", ")
                    ));
                }
            }
        }
        Ok(())
    }

    /// The settings of `method` from `m`, after refusing other methods' flags.
    pub fn settings(
        self,
        m: &ArgMatches,
        method: &'static Method,
    ) -> Result<Box<dyn Settings>, String> {
        self.check_flags(m, &[method])?;
        (method.from_args)(m)
    }
}

/// The `--method` value parser over a [`Table`]: names with their one-line help.
#[derive(Clone, Copy, Debug)]
pub struct MethodParser(pub Table);

impl clap::builder::TypedValueParser for MethodParser {
    type Value = &'static Method;

    fn parse_ref(
        &self,
        cmd: &Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<Self::Value, clap::Error> {
        let name = value.to_string_lossy();
        self.0.get(name.trim()).ok_or_else(|| {
            let mut e = clap::Error::new(clap::error::ErrorKind::InvalidValue).with_cmd(cmd);
            use clap::error::{ContextKind, ContextValue};
            if let Some(a) = arg {
                e.insert(ContextKind::InvalidArg, ContextValue::String(a.to_string()));
            }
            e.insert(
                ContextKind::InvalidValue,
                ContextValue::String(name.into_owned()),
            );
            e.insert(
                ContextKind::ValidValue,
                ContextValue::Strings(self.0.names().iter().map(|s| s.to_string()).collect()),
            );
            e
        })
    }

    fn possible_values(
        &self,
    ) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        Some(Box::new(self.0 .0.iter().map(|m| {
            clap::builder::PossibleValue::new(m.name).help(m.about)
        })))
    }
}

/// Every method's flags as one clap group (`#[command(flatten)]`); the flags are read by
/// [`MethodArgs::settings`] once the method is known.
#[derive(Clone, Debug, Default)]
pub struct MethodArgs {
    matches: ArgMatches,
}

impl MethodArgs {
    /// The settings of `method` from the flags given (other methods' flags refused).
    pub fn settings(&self, method: &'static Method) -> Result<Box<dyn Settings>, String> {
        super::TABLE.settings(&self.matches, method)
    }

    /// Refuses flags that none of `methods` reads.
    pub fn check(&self, methods: &[&'static Method]) -> Result<(), String> {
        super::TABLE.check_flags(&self.matches, methods)
    }

    /// Whether the flag `--long` was given on the command line.
    pub fn given(&self, long: &str) -> bool {
        super::TABLE.groups().iter().any(|g| {
            g.names().iter().any(|(id, l)| {
                l == long && self.matches.value_source(id) == Some(ValueSource::CommandLine)
            })
        })
    }

    /// The settings of `method` without the cross-method check (see [`MethodArgs::check`]).
    pub fn own_settings(&self, method: &'static Method) -> Result<Box<dyn Settings>, String> {
        (method.from_args)(&self.matches)
    }
}

impl FromArgMatches for MethodArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        Ok(MethodArgs { matches: m.clone() })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        self.matches = m.clone();
        Ok(())
    }
}

impl clap::Args for MethodArgs {
    fn augment_args(cmd: Command) -> Command {
        super::TABLE.augment(cmd)
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        super::TABLE.augment(cmd)
    }
}
