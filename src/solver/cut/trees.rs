//! The light trees of a render seen by a cut: bounds, representatives' estimates and
//! where their shadow rays go, shared by Lightcuts, reconstruction cuts and MDLC.

use super::bounds;
use crate::light::shading::ShadeCtx;
use crate::light::tree::{Kind, LightNode, LightTree, LightTrees};
use crate::light::{DirectionalVpl, OmniVpl, OrientedVpl};
use crate::math::Rgb;
use crate::solver::Frame;
use crate::visibility::Ray;
use std::borrow::Cow;
use std::time::Instant;

/// The scalar a bound and an estimate are compared by: the sum of the RGB channels (the
/// L1 norm that `manylight diff` measures relative error in).
#[inline]
pub(crate) fn magnitude(c: Rgb) -> f32 {
    c.x + c.y + c.z
}
/// The frame's light trees — prepared beforehand (`prepare --light-tree`) or built now,
/// seeded like the VPLs (`[vpl] seed`) so that both are the same trees — and the seconds
/// the build took (0 when prepared). Shared by Lightcuts and MDLC.
pub(crate) fn frame_trees<'a>(frame: &Frame<'a>) -> (Cow<'a, LightTrees>, f64) {
    let t0 = Instant::now();
    let trees = match frame.light_trees {
        Some(t) => Cow::Borrowed(t),
        None => Cow::Owned(LightTrees::build(
            frame.lights,
            frame.scene.diagonal(),
            frame.scene.vpl.seed,
        )),
    };
    (trees, t0.elapsed().as_secs_f64())
}

/// The three light trees of a render with the light arrays their nodes index; shared by
/// Lightcuts, reconstruction cuts and MDLC.
pub(crate) struct Trees<'a> {
    pub(crate) trees: [&'a LightTree; 3],
    omni: &'a [OmniVpl],
    oriented: &'a [OrientedVpl],
    directional: &'a [DirectionalVpl],
    pub(crate) clamp: f32,
}

impl<'a> Trees<'a> {
    pub(crate) fn new(built: &'a LightTrees, frame: &Frame<'a>) -> Trees<'a> {
        Trees {
            trees: [&built.omni, &built.oriented, &built.directional],
            omni: &frame.lights.omni,
            oriented: &frame.lights.oriented,
            directional: &frame.lights.directional,
            clamp: frame.scene.vpl.clamp.unwrap_or(f32::INFINITY),
        }
    }
}

impl Trees<'_> {
    /// Upper bound (channel sum) of node `node` of tree `tree` at one gather point
    /// ([`bounds`]), leaves included.
    #[inline]
    pub(crate) fn node_bound(&self, bc: &bounds::BoundCtx, tree: u8, node: &LightNode) -> f32 {
        magnitude(match self.trees[tree as usize].kind {
            Kind::Omni => bounds::point_cluster_bound(node, bc, false, self.clamp),
            Kind::Oriented => bounds::point_cluster_bound(node, bc, true, self.clamp),
            Kind::Directional => bounds::directional_cluster_bound(node, bc),
        })
    }

    /// Error bound of a node (channel sum; 0 for leaves, which are exact).
    #[inline]
    pub(crate) fn bound(
        &self,
        ctxs: &(ShadeCtx, bounds::BoundCtx),
        tree: u8,
        node: &LightNode,
    ) -> f32 {
        if node.is_leaf() {
            return 0.0;
        }
        self.node_bound(&ctxs.1, tree, node)
    }

    /// Unshadowed contribution of a node's representative at the cluster's intensity, and
    /// where its shadow ray goes.
    ///
    /// A leaf holds its light itself (its box is the light's position, or direction, and
    /// its cone axis the light's normal), so leaves are shaded without reading the light
    /// array.
    #[inline]
    pub(crate) fn shade(&self, ctx: &ShadeCtx, tree: u8, node: &LightNode) -> (Rgb, Target) {
        let leaf = node.is_leaf();
        match self.trees[tree as usize].kind {
            Kind::Omni => {
                let position = if leaf {
                    node.min
                } else {
                    self.omni[node.rep as usize].position
                };
                let l = OmniVpl {
                    position,
                    intensity: node.intensity,
                };
                (ctx.omni(&l), Target::Point(position))
            }
            Kind::Oriented => {
                let (position, normal) = if leaf {
                    (node.min, node.axis)
                } else {
                    let rep = &self.oriented[node.rep as usize];
                    (rep.position, rep.normal)
                };
                let l = OrientedVpl {
                    position,
                    normal,
                    intensity: node.intensity,
                };
                (ctx.oriented(&l), Target::Point(position))
            }
            Kind::Directional => {
                let direction = if leaf {
                    node.axis
                } else {
                    self.directional[node.rep as usize].direction
                };
                let l = DirectionalVpl {
                    direction,
                    irradiance: node.intensity,
                };
                (ctx.directional(&l), Target::Direction(direction))
            }
        }
    }

    /// Unshadowed estimate of a node (representative at the cluster's intensity), its
    /// error bound (channel sum; 0 for leaves) and the point its shadow ray goes to.
    #[inline]
    pub(crate) fn eval(
        &self,
        ctxs: &(ShadeCtx, bounds::BoundCtx),
        tree: u8,
        node: &LightNode,
    ) -> (Rgb, f32, Target) {
        let (est, target) = self.shade(&ctxs.0, tree, node);
        (est, self.bound(ctxs, tree, node), target)
    }
}

/// Where a representative's shadow ray goes.
#[derive(Clone, Copy)]
pub(crate) enum Target {
    Point(glam::Vec3),
    Direction(glam::Vec3),
}

impl Target {
    /// The shadow ray from the gather point (`None`: the light is at the point itself).
    #[inline]
    pub(crate) fn ray(self, ctx: &ShadeCtx) -> Option<Ray> {
        match self {
            Target::Point(p) => ctx.segment_to(p),
            Target::Direction(d) => Some(ctx.ray_towards(d)),
        }
    }
}
