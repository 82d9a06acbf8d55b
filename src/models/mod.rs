//! The balance models, one file each, and the registry that lists them.
//!
//! Each model is derived from the multi-body ZMP equation (moment balance about the CoP),
//! `sum_i m_i [ z_i xdd_i - (x_i - p)(zdd_i + g) ] = z_F F`, not copied from the printed forms;
//! see the module docs for each model's assumptions. `leg` holds the swing-leg kinematics TMIPM
//! and MMIPM share.
//!
//! A model file holds the equations ([`BalanceModel`]) and the model's descriptor
//! ([`RegisteredModel::INFO`]: names, summary, actuators, stable tag, how theory applies). The
//! `registry!` list below turns the files into [`ModelKind`] (which model) and [`Model`] (a model
//! with its parameters, statically dispatched); everything else that depends on the set of models
//! (parsing, CLI defaults, error texts, FMU descriptions, the study's theory, telemetry signals,
//! snapshot tags) reads the descriptors. Adding a model: `docs/adding-a-model.md`.

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::model::{
    BalanceModel, Capabilities, Figure, Input, LipmEquivalent, ModelInfo, Outputs, RegisteredModel,
    State, StateLayout, StateVar,
};
use crate::params::{ParamError, Params};

#[cfg(feature = "test-model")]
pub mod dcm;
pub mod elippfm;
pub mod ip;
pub mod leg;
pub mod lipm;
pub mod lippfm;
pub mod mmipm;
pub mod tmipm;

/// Declares [`ModelKind`], [`Model`] and their dispatch from one list of `Variant => Type` lines
/// (attributes such as `cfg` apply to the whole line).
macro_rules! registry {
    ($( $(#[$attr:meta])* $variant:ident => $ty:ty, )*) => {
        /// Which balance model: one variant per registered model, in registry order (the
        /// paper's order, which files and tables follow).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
        pub enum ModelKind {
            $( $(#[$attr])* #[doc = concat!("See [`", stringify!($ty), "`].")] $variant, )*
        }

        /// Every registered model, in registry order.
        const REGISTERED: &[ModelKind] = &[ $( $(#[$attr])* ModelKind::$variant, )* ];

        impl ModelKind {
            /// The model's descriptor.
            pub const fn info(self) -> &'static ModelInfo {
                match self {
                    $( $(#[$attr])* ModelKind::$variant => &<$ty as RegisteredModel>::INFO, )*
                }
            }
        }

        /// One model with its parameters: static dispatch over [`BalanceModel`].
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Model {
            $( $(#[$attr])* #[doc = concat!("See [`", stringify!($ty), "`].")] $variant($ty), )*
        }

        macro_rules! dispatch {
            ($self_:ident, $m:ident => $e:expr) => {
                match $self_ {
                    $( $(#[$attr])* Model::$variant($m) => $e, )*
                }
            };
        }

        impl Model {
            /// Builds a model from validated parameters.
            pub fn new(kind: ModelKind, p: &Params) -> Result<Self, ParamError> {
                p.validate()?;
                Ok(match kind {
                    $( $(#[$attr])* ModelKind::$variant => {
                        Model::$variant(<$ty as RegisteredModel>::from_params(p))
                    } )*
                })
            }

            /// Which model this is.
            pub fn kind(&self) -> ModelKind {
                match self {
                    $( $(#[$attr])* Model::$variant(_) => ModelKind::$variant, )*
                }
            }

            /// Runs `f` on the concrete model inside: one dispatch for the whole of `f`, whose
            /// model calls the compiler then sees and inlines.
            #[inline]
            pub fn with<F: WithModel>(&self, f: F) -> F::Output {
                match self {
                    $( $(#[$attr])* Model::$variant(m) => f.call(m), )*
                }
            }

            /// [`Model::with`] for code that holds the model's owner mutably (a simulator
            /// stepping itself), which a borrow of the model inside would forbid: the concrete
            /// model is copied (not the whole enum, whose size is its largest variant's: a
            /// `memcpy` call per step), then `make` builds the code from the owner.
            #[inline]
            pub fn with_owner<'a, S, F: WithModel>(
                owner: &'a mut S,
                model: impl Fn(&S) -> &Model,
                make: impl FnOnce(&'a mut S) -> F,
            ) -> F::Output {
                match model(&*owner) {
                    $( $(#[$attr])* Model::$variant(m) => {
                        let m = *m;
                        make(owner).call(&m)
                    } )*
                }
            }
        }
    };
}

registry! {
    Ip => ip::Ip,
    Lipm => lipm::Lipm,
    Tmipm => tmipm::Tmipm,
    Mmipm => mmipm::Mmipm,
    Lippfm => lippfm::Lippfm,
    Elippfm => elippfm::Elippfm,
    #[cfg(feature = "test-model")]
    Dcm => dcm::Dcm,
}

impl ModelKind {
    /// How many models are registered.
    pub const COUNT: usize = REGISTERED.len();

    /// Every model, in registry order.
    pub const ALL: [ModelKind; ModelKind::COUNT] = {
        let mut all = [REGISTERED[0]; ModelKind::COUNT];
        let mut i = 0;
        while i < ModelKind::COUNT {
            all[i] = REGISTERED[i];
            i += 1;
        }
        all
    };

    /// Short lower-case name used on the command line and in files.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The paper's name, also the FMU model identifier.
    pub fn display_name(self) -> &'static str {
        self.info().display_name
    }

    /// Which actuators the model has.
    pub fn capabilities(self) -> Capabilities {
        self.info().capabilities
    }

    /// The model with stable tag `tag` (saved states), if one is registered.
    pub fn from_tag(tag: u8) -> Option<ModelKind> {
        ModelKind::ALL.into_iter().find(|k| k.info().tag == tag)
    }

    /// Every model's [`ModelKind::name`], joined by `sep`, the last two by `last`
    /// (`"ip, lipm or elippfm"`), for help and error texts.
    pub fn name_list(sep: &str, last: &str) -> String {
        let names: Vec<&str> = ModelKind::ALL.iter().map(|k| k.name()).collect();
        match names.split_last() {
            Some((tail, [])) => (*tail).to_string(),
            Some((tail, head)) => format!("{}{last}{tail}", head.join(sep)),
            None => String::new(),
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.display_name())
    }
}

/// An unknown model name on the command line or in a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownModel(pub String);

impl fmt::Display for UnknownModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let expected = ModelKind::name_list(", ", ", ");
        write!(f, "unknown model `{}`; expected one of {expected}", self.0)
    }
}

impl std::error::Error for UnknownModel {}

impl FromStr for ModelKind {
    type Err = UnknownModel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        ModelKind::ALL
            .into_iter()
            .find(|k| k.name() == lower)
            .ok_or_else(|| UnknownModel(s.to_string()))
    }
}

/// Code generic over the concrete model, run by [`Model::with`]: the run loop's inner loop is
/// one, so its RK4 stages, controller and monitor call the model's equations directly rather
/// than through the [`Model`] enum at every evaluation.
pub trait WithModel {
    /// What the code returns.
    type Output;
    /// Runs on `model`.
    fn call<M: BalanceModel>(self, model: &M) -> Self::Output;
}

impl BalanceModel for Model {
    fn states(&self) -> &'static [StateVar] {
        dispatch!(self, m => m.states())
    }
    fn layout(&self) -> StateLayout {
        dispatch!(self, m => m.layout())
    }
    fn initial_state(&self, x0: f64, xd0: f64) -> State {
        dispatch!(self, m => m.initial_state(x0, xd0))
    }
    fn derivative(&self, s: &State, u: &Input) -> State {
        dispatch!(self, m => m.derivative(s, u))
    }
    fn outputs(&self, s: &State, u: &Input) -> Outputs {
        dispatch!(self, m => m.outputs(s, u))
    }
    fn lipm(&self) -> LipmEquivalent {
        dispatch!(self, m => m.lipm())
    }
    fn hip_inertia(&self) -> f64 {
        dispatch!(self, m => m.hip_inertia())
    }
    fn figure(&self, out: &Outputs) -> Figure {
        dispatch!(self, m => m.figure(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_tags_and_identifiers_are_unique_and_parse_back() {
        for (i, a) in ModelKind::ALL.iter().enumerate() {
            assert_eq!(a.name().parse::<ModelKind>(), Ok(*a));
            assert_eq!(a.display_name().parse::<ModelKind>(), Ok(*a));
            assert_eq!(ModelKind::from_tag(a.info().tag), Some(*a));
            let id = a.display_name();
            assert!(
                id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                    && !id.starts_with(|c: char| c.is_ascii_digit()),
                "{id} is not a C identifier (FMU model identifier)"
            );
            for b in &ModelKind::ALL[i + 1..] {
                assert_ne!(a.name(), b.name());
                assert_ne!(a.display_name(), b.display_name());
                assert_ne!(a.info().tag, b.info().tag, "{a} and {b} share a tag");
            }
            let p = Params::default();
            let m = Model::new(*a, &p).expect("default parameters are valid");
            assert_eq!(m.kind(), *a);
            assert_eq!(
                m.layout().flywheel.is_some(),
                a.capabilities().flywheel,
                "{a}: flywheel states iff a flywheel"
            );
            assert_eq!(m.layout().height.is_some(), a.capabilities().height);
        }
    }

    #[test]
    fn the_paper_models_keep_their_order_and_tags() {
        // Saved FMU states name models by tag: these numbers are a file format.
        let paper = [
            (ModelKind::Ip, 0),
            (ModelKind::Lipm, 1),
            (ModelKind::Tmipm, 2),
            (ModelKind::Mmipm, 3),
            (ModelKind::Lippfm, 4),
            (ModelKind::Elippfm, 5),
        ];
        for (i, (kind, tag)) in paper.into_iter().enumerate() {
            assert_eq!(ModelKind::ALL[i], kind);
            assert_eq!(kind.info().tag, tag);
        }
        // The shipped registry's error text, as it read before the registry existed.
        #[cfg(not(feature = "test-model"))]
        assert_eq!(
            UnknownModel("x".into()).to_string(),
            "unknown model `x`; expected one of ip, lipm, tmipm, mmipm, lippfm, elippfm"
        );
        let list = ModelKind::name_list(", ", " or ");
        let last = ModelKind::ALL[ModelKind::COUNT - 1].name();
        assert!(
            list.ends_with(&format!(" or {last}")) && list.matches(" or ").count() == 1,
            "{list}"
        );
    }
}
