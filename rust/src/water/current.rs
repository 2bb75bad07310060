//! The current's components: one registry ([`currents!`] below) of the kinds, each its own
//! type behind [`CurrentKind`] (its configuration, the `current` keyword's dict) and
//! [`DrawnCurrent`] (what one episode draws from it). Everything a kind's name selects — the
//! keyword's parsing and errors, the ranges and units of its parameters, validation, the
//! draw, the field, the reset info's `water` entry — is derived from that one entry and the
//! kind's [`CurrentKind::PARAMS`]: a new kind is its type (in `kinds.rs` or a file of its own)
//! plus one line in the registry.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::kinds::{GaussMarkov, GaussMarkovSpec, Shear, ShearSpec, Uniform, UniformSpec};
use super::kinds::{Vortex, VortexSpec};
use crate::error::{Error, Range, Result};
use crate::schema::Param;

/// One parameter of a current kind: its name in the keyword's dict, unit, allowed range, and
/// how many numbers it holds (1, or 2 for a position [x, y]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// The dict key.
    pub name: &'static str,
    /// Unit of each number.
    pub unit: &'static str,
    /// Allowed range of each number (of each end of a `[low, high]`).
    pub range: Range,
    /// Numbers it holds: 1, or 2 for a position.
    pub len: usize,
}

/// A kind of current component, as configured (every number a [`Param`]).
pub trait CurrentKind: Sized {
    /// The `kind` name in the `current` keyword.
    const NAME: &'static str;
    /// Its parameters, in the dict's documented order (also the order they are drawn in).
    const PARAMS: &'static [ParamSpec];
    /// Its field, in a line (the docs' table of current kinds).
    const DOC: &'static str;
    /// What one episode draws from it.
    type Drawn: DrawnCurrent;
    /// The kind from its parameters in [`Self::PARAMS`] order, each of its `len`.
    fn from_values(values: &[&[Param]]) -> Self;
    /// Its parameters in [`Self::PARAMS`] order.
    fn values(&self) -> Vec<Vec<Param>>;
    /// One episode's component, its numbers drawn from `rng` in parameter order.
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, dt: f64) -> Self::Drawn;
}

/// One episode's component of a kind: its field, and its state where it has one.
pub trait DrawnCurrent {
    /// Its velocity at `position` (world frame, m/s).
    fn velocity_at(&self, position: [f64; 2]) -> [f64; 2];
    /// Advances its state by one step (turbulence); a steady field has none.
    fn advance<R: Rng + ?Sized>(&mut self, _rng: &mut R) {}
    /// The numbers it was drawn with, by name (the reset info's `water`): one number, or a
    /// list of them.
    fn drawn(&self) -> Vec<(&'static str, Vec<f64>)>;
}

/// The registry: `Variant(Spec, Drawn)`, one line per kind, in the docs' order. Generates
/// [`CurrentSpec`] and [`Current`] (serialised as the struct variants they replaced: the
/// same snapshot bytes) and their dispatch.
macro_rules! currents {
    ($($variant:ident($spec:ident, $drawn:ident)),+ $(,)?) => {
        /// One component of the current, as configured.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        pub enum CurrentSpec {
            $(
                #[doc = concat!("A `", stringify!($variant), "` component.")]
                $variant($spec),
            )+
        }

        /// One component of one episode's current (its numbers drawn; turbulence with its
        /// state).
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        pub enum Current {
            $(
                #[doc = concat!("A drawn `", stringify!($variant), "` component.")]
                $variant($drawn),
            )+
        }

        impl CurrentSpec {
            /// Every kind's name, parameters and field, in registry order.
            pub const KINDS: &'static [(&'static str, &'static [ParamSpec], &'static str)] = &[$((
                <$spec as CurrentKind>::NAME,
                <$spec as CurrentKind>::PARAMS,
                <$spec as CurrentKind>::DOC,
            )),+];

            /// The component's kind, as the `current` keyword spells it.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(CurrentSpec::$variant(_) => <$spec as CurrentKind>::NAME,)+
                }
            }

            /// Its parameters, in order, with their values.
            pub fn params(&self) -> Vec<(&'static ParamSpec, Vec<Param>)> {
                match self {
                    $(CurrentSpec::$variant(c) => <$spec as CurrentKind>::PARAMS
                        .iter()
                        .zip(c.values())
                        .collect(),)+
                }
            }

            /// The component of kind `kind` from its values in parameter order.
            fn from_values(kind: &str, values: &[&[Param]]) -> Option<Self> {
                $(
                    if kind == <$spec as CurrentKind>::NAME {
                        return Some(CurrentSpec::$variant(<$spec>::from_values(values)));
                    }
                )+
                None
            }

            /// The component of one episode, its numbers drawn from `rng` in parameter order.
            pub(super) fn draw<R: Rng + ?Sized>(&self, rng: &mut R, dt: f64) -> Current {
                match self {
                    $(CurrentSpec::$variant(c) => Current::$variant(c.draw(rng, dt)),)+
                }
            }
        }

        impl Current {
            /// This component's velocity at `position` (m/s).
            #[inline]
            pub fn velocity_at(&self, position: [f64; 2]) -> [f64; 2] {
                match self {
                    $(Current::$variant(c) => c.velocity_at(position),)+
                }
            }

            /// Advances its state by one step (turbulence draws two normals; a steady field
            /// draws nothing).
            #[inline]
            pub fn advance<R: Rng + ?Sized>(&mut self, rng: &mut R) {
                match self {
                    $(Current::$variant(c) => c.advance(rng),)+
                }
            }

            /// Its kind's name.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(Current::$variant(_) => <$spec as CurrentKind>::NAME,)+
                }
            }

            /// The numbers it was drawn with, by name.
            pub fn drawn(&self) -> Vec<(&'static str, Vec<f64>)> {
                match self {
                    $(Current::$variant(c) => c.drawn(),)+
                }
            }
        }
    };
}

currents! {
    Uniform(UniformSpec, Uniform),
    Vortex(VortexSpec, Vortex),
    Shear(ShearSpec, Shear),
    GaussMarkov(GaussMarkovSpec, GaussMarkov),
}

impl CurrentSpec {
    /// The parameters of kind `kind`, in order, or `None` for an unknown kind.
    pub fn params_of(kind: &str) -> Option<&'static [ParamSpec]> {
        Self::KINDS.iter().find(|(name, ..)| *name == kind).map(|(_, params, _)| *params)
    }

    /// Whether parameter `name` is a position ([x, y]) in any kind.
    pub fn is_position(name: &str) -> bool {
        Self::KINDS
            .iter()
            .flat_map(|(_, params, _)| params.iter())
            .any(|p| p.name == name && p.len == 2)
    }

    /// A component of `kind` from its parameters by name (each checked: every name given
    /// once, positions 2 values, the rest 1); errors name `field` (e.g. `current[1]`).
    pub fn from_params(field: &str, kind: &str, params: &[(String, Vec<Param>)]) -> Result<Self> {
        let Some(specs) = Self::params_of(kind) else {
            let kinds: Vec<String> = Self::KINDS.iter().map(|(k, ..)| format!("{k:?}")).collect();
            return Err(Error::config(
                format!("{field}.kind"),
                format!("must be one of {}, got {kind:?}", kinds.join(", ")),
            ));
        };
        let names = || specs.iter().map(|p| p.name).collect::<Vec<_>>().join(", ");
        if let Some((extra, _)) = params.iter().find(|(n, _)| !specs.iter().any(|p| p.name == n)) {
            return Err(Error::config(
                format!("{field}.{extra}"),
                format!("a {kind:?} component takes {}", names()),
            ));
        }
        let mut values: Vec<&[Param]> = Vec::with_capacity(specs.len());
        for spec in specs {
            let Some((_, v)) = params.iter().find(|(n, _)| n == spec.name) else {
                return Err(Error::config(
                    format!("{field}.{}", spec.name),
                    format!("a {kind:?} component needs {}", names()),
                ));
            };
            if v.len() != spec.len {
                let what = if spec.len == 2 { "[x, y]" } else { "a number or [low, high]" };
                return Err(Error::config(
                    format!("{field}.{}", spec.name),
                    format!("must be {what}"),
                ));
            }
            values.push(v);
        }
        Ok(Self::from_values(kind, &values).expect("the kind is registered"))
    }

    /// Checks every parameter against its range, naming `current[i].name`.
    pub(super) fn validate(&self, i: usize) -> Result<()> {
        for (spec, values) in self.params() {
            for p in values {
                p.check(&format!("current[{i}].{}", spec.name), spec.range, spec.unit)?;
            }
        }
        Ok(())
    }
}
