//! The registry of reference agents: one line each in [`agents!`] below. From it come
//! [`AnyAgent`] (any registered agent, serialisable for pickle) with its dispatch, and
//! [`KINDS`], which the bindings (`AgentCore`, `agent_keys`, `agent_kinds`), the school's
//! distributed controller, `fishenv.agents` (a class per kind) and the docs' keyword tables
//! all read. A new agent is its own module implementing [`Agent`] and [`RegisteredAgent`],
//! plus one line here.

use serde::{Deserialize, Serialize};

use super::dwa::Dwa;
use super::mlp::{Mlp, MlpWeights};
use super::nmpc::Nmpc;
use super::pure_pursuit::PurePursuit;
use super::report::{Detail, Report};
use super::situation::Situation;
use super::Agent;
use crate::error::{Error, Result};
use crate::model::State;
use crate::overlay::Overlay;
use crate::schema::Keyword;
use crate::snapshot::Restore;

/// What the registry needs of an agent besides [`Agent`]: its kind, its keyword table and
/// how it is built from its config.
pub trait RegisteredAgent: Agent + Sized {
    /// Its config, every field a keyword of [`Self::KEYWORDS`].
    type Config: Default + Clone + 'static;
    /// Its kind, the one spelling every interface uses (`AgentCore(kind)`, `agent_keys`).
    const KIND: &'static str;
    /// Its Python class in `fishenv.agents`.
    const CLASS: &'static str;
    /// What it is, in a line (the generated class's docstring, `agent_kinds()`).
    const SUMMARY: &'static str;
    /// Its keywords (unit, range, doc).
    const KEYWORDS: &'static [Keyword<Self::Config>];
    /// Whether it is a learned policy built from weights (and only from them).
    const TAKES_WEIGHTS: bool = false;
    /// The agent of `config` (its ranges checked) and, for a learned policy, its `weights`.
    fn build(config: Self::Config, weights: Option<MlpWeights>) -> Result<Self>;
}

/// One registered kind, as the interfaces describe it.
#[derive(Debug, Clone, Copy)]
pub struct Kind {
    /// [`RegisteredAgent::KIND`].
    pub kind: &'static str,
    /// [`RegisteredAgent::CLASS`].
    pub class: &'static str,
    /// [`RegisteredAgent::SUMMARY`].
    pub summary: &'static str,
    /// [`RegisteredAgent::TAKES_WEIGHTS`].
    pub takes_weights: bool,
}

/// Code written once for every registered agent type: [`visit`] runs it for a kind's type.
pub trait Visitor {
    /// What it gives.
    type Output;
    /// Runs for the registered type `A`.
    fn visit<A: RegisteredAgent + Into<AnyAgent>>(self) -> Self::Output;
}

/// The registry: `Variant(Type)`, one line per agent, boxed where the agent is large.
macro_rules! agents {
    ($($variant:ident($ty:ty, $boxed:ty)),+ $(,)?) => {
        /// Any registered agent (serialisable: pickle and deepcopy of `AgentCore`).
        #[derive(Serialize, Deserialize)]
        pub enum AnyAgent {
            $(
                #[doc = concat!("A `", stringify!($ty), "`.")]
                $variant($boxed),
            )+
        }

        /// Every registered kind, in the docs' order.
        pub const KINDS: &[Kind] = &[$(Kind {
            kind: <$ty as RegisteredAgent>::KIND,
            class: <$ty as RegisteredAgent>::CLASS,
            summary: <$ty as RegisteredAgent>::SUMMARY,
            takes_weights: <$ty as RegisteredAgent>::TAKES_WEIGHTS,
        }),+];

        $(
            impl From<$ty> for AnyAgent {
                fn from(agent: $ty) -> Self {
                    AnyAgent::$variant(agent.into())
                }
            }
        )+

        /// Runs `visitor` for the type registered as `kind`; an unknown kind is an error
        /// listing the registered ones.
        pub fn visit<V: Visitor>(kind: &str, visitor: V) -> Result<V::Output> {
            $(
                if kind == <$ty as RegisteredAgent>::KIND {
                    return Ok(visitor.visit::<$ty>());
                }
            )+
            let kinds: Vec<String> = KINDS.iter().map(|k| format!("{:?}", k.kind)).collect();
            Err(Error::argument(
                "kind",
                format!("unknown agent kind {kind:?}; expected one of {}", kinds.join(", ")),
            ))
        }

        impl Restore for AnyAgent {
            fn restore(&mut self) -> Result<()> {
                match self {
                    $(AnyAgent::$variant(a) => a.restore(),)+
                }
            }
        }

        impl AnyAgent {
            /// Its kind.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(AnyAgent::$variant(_) => <$ty as RegisteredAgent>::KIND,)+
                }
            }

            /// The agent itself.
            pub fn agent(&self) -> &dyn Agent {
                match self {
                    $(AnyAgent::$variant(a) => &**a,)+
                }
            }

            /// The agent itself, mutably.
            pub fn agent_mut(&mut self) -> &mut dyn Agent {
                match self {
                    $(AnyAgent::$variant(a) => &mut **a,)+
                }
            }

            /// The MLP's weights, for a learned policy.
            pub fn weights(&self) -> Option<&MlpWeights> {
                match self {
                    AnyAgent::Mlp(a) => Some(a.weights()),
                    _ => None,
                }
            }
        }
    };
}

agents! {
    Nmpc(Nmpc, Box<Nmpc>),
    PurePursuit(PurePursuit, Box<PurePursuit>),
    Dwa(Dwa, Box<Dwa>),
    Mlp(Mlp, Box<Mlp>),
}

/// The registered kind `kind`, if any.
pub fn find(kind: &str) -> Option<&'static Kind> {
    KINDS.iter().find(|k| k.kind == kind)
}

impl Agent for AnyAgent {
    fn reset(&mut self, situation: &Situation) -> Result<()> {
        self.agent_mut().reset(situation)
    }
    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        self.agent_mut().act(situation)
    }
    fn last_report(&self) -> Report {
        self.agent().last_report()
    }
    fn overlay(&self) -> Overlay {
        self.agent().overlay()
    }
    fn details(&self) -> Vec<(&'static str, Detail)> {
        self.agent().details()
    }
    fn planned_states(&self) -> &[State] {
        self.agent().planned_states()
    }
    fn horizons_in_use(&self) -> Option<(usize, usize, f64)> {
        self.agent().horizons_in_use()
    }
    fn current_estimate(&self) -> [f64; 2] {
        self.agent().current_estimate()
    }
    fn planned_positions(&self, out: &mut Vec<[f64; 2]>) {
        self.agent().planned_positions(out)
    }
    fn plan_step(&self) -> Option<f64> {
        self.agent().plan_step()
    }
}
