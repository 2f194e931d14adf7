//! What the importer reports as it is handed things: warnings and approximations, the
//! names and parameters pbrt-v4 would refuse, and the memory a parse holds before it
//! allocates.

use super::params::{excerpt, Params};
use super::{At, Importer};
use crate::util::error::{Error, Result};
use std::path::Path;

impl Importer {
    pub(crate) fn warn(&mut self, at: &At, line: usize, msg: impl Into<String>) {
        self.warnings
            .push(format!("{}:{line}: {}", at.0.display(), msg.into()));
    }

    /// A warning that also enters the one-line summary of approximations.
    pub(crate) fn approx(&mut self, at: &At, what: impl Into<String>) {
        let what = what.into();
        self.warn(at, at.1, format!("approximated: {what}"));
        self.approximations.insert(what);
    }

    /// Reports the parameters of `what` (e.g. `shape "sphere"`) that were never looked
    /// up: an error naming the first, as pbrt-v4 refuses unused parameters, or with
    /// [`Importer::unknown_is_error`] off a warning for each.
    pub(crate) fn report_unused(&mut self, ps: &Params, at: &At, what: &str) -> Result<()> {
        for (line, p) in ps.unused().collect::<Vec<_>>() {
            self.unknown(
                at,
                line,
                format!("{what}: unknown parameter {}", excerpt(&p)),
            )?;
        }
        Ok(())
    }

    /// Something the scene names that pbrt-v4 does not know (a directive, parameter or
    /// type): an error, or with [`Importer::unknown_is_error`] off a warning (`what` is
    /// then skipped).
    pub(crate) fn unknown(&mut self, at: &At, line: usize, what: String) -> Result<()> {
        if self.unknown_is_error {
            return Err(Error::input(
                &at.0,
                Some(line),
                format!("{what} (--lenient to skip it with a warning)"),
            ));
        }
        self.warn(at, line, format!("{what} ignored"));
        Ok(())
    }

    /// Checks that `bytes` more than the parse holds fit in memory (`what` names them in
    /// a refusal, which names `path`).
    pub(crate) fn reserve_parse(&self, what: &str, bytes: u64, path: &Path) -> Result<()> {
        let mut peak = self.data.memory.clone();
        peak.add("pbrt text and inline meshes being read", self.held);
        peak.add(what, bytes);
        crate::util::memory::check_for(&peak, "loading it", path)
    }

    /// Refuses a type name `ty` of a `kind` of object (shape, light, …) that pbrt-v4 does
    /// not have (`known`), when [`Importer::unknown_is_error`]; types pbrt-v4 has but the
    /// importer does not support are the caller's to approximate or skip.
    pub(crate) fn known_type(
        &mut self,
        at: &At,
        kind: &str,
        ty: &str,
        known: &[&str],
    ) -> Result<()> {
        if self.unknown_is_error && !known.contains(&ty) {
            return self.unknown(
                at,
                at.1,
                format!("{kind} type {} is not one of pbrt-v4's", excerpt(ty)),
            );
        }
        Ok(())
    }
}
