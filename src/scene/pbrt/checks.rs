//! What the pbrt parser checks as it reads: the memory its shapes and parameter lists
//! will take, and named materials resolved once the scene is read.

use super::lexer::Cursor;
use super::{At, Parser};
use crate::scene::import::params::{excerpt, Params};
use crate::util::error::{Error, Result};

impl Parser {
    /// Adds `bytes` to the cost of the scene's shapes ([`crate::scene::import::Shape::cost`]) and checks that
    /// it fits in memory with what the parse holds, before the shapes are added: a refusal
    /// names the statement at `at`.
    pub(crate) fn reserve_shapes(&mut self, bytes: u64, at: &At) -> Result<()> {
        self.shape_cost = self.shape_cost.saturating_add(bytes);
        let cost = self.shape_cost;
        self.imp
            .reserve_parse("shapes and the geometry they will place", cost, &at.0)
            .map_err(|e| match e {
                Error::Input { message, .. } => Error::input(&at.0, Some(at.1), message),
                other => other,
            })
    }

    /// Once every file is read: a named material used but never made is an error at its
    /// first use; shapes of one made `interface` after their use are dropped.
    pub(crate) fn check_materials(&mut self) -> Result<()> {
        let first = self
            .pending_materials
            .iter()
            .min_by(|a, b| (&a.1 .1 .0, a.1 .1 .1).cmp(&(&b.1 .1 .0, b.1 .1 .1)));
        if let Some((n, (_, at))) = first {
            return Err(Error::input(
                &at.0,
                Some(at.1),
                format!("NamedMaterial {} was never made", excerpt(n)),
            ));
        }
        if !self.interface_slots.is_empty() {
            let slots = std::mem::take(&mut self.interface_slots);
            self.imp.shapes.retain(|s| !slots.contains(&s.material));
            for list in self.objects.values_mut() {
                list.retain(|s| !slots.contains(&s.material));
            }
        }
        Ok(())
    }

    /// The parameter list at `c`, each bracketed list checked against memory before it
    /// is read.
    pub(super) fn params(&mut self, c: &mut Cursor) -> Result<Params> {
        let path = c.path.clone();
        c.params(&mut |what, bytes| self.imp.reserve_parse(what, bytes, &path))
    }
}
