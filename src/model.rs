//! The balance-model interface shared by the six models: state, inputs, outputs, capabilities.
//!
//! Conventions (sagittal plane): x forward from the stance ankle, z up, angles positive when the
//! body pitches forward. The CoP `p` is confined to the foot, `omega` is the model's LIPM-equivalent
//! natural frequency, the capture point (DCM) is `xi = x + xdot/omega` and the CMP is
//! `c = p + tau_w/(m g)`, so that `xi_dot = omega (xi - c)` for every LIPM-type model.
//! This module knows nothing about integration, controllers, files or FMI.

use nalgebra::SVector;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

use crate::models::{
    elippfm::Elippfm, ip::Ip, lipm::Lipm, lippfm::Lippfm, mmipm::Mmipm, tmipm::Tmipm,
};
use crate::params::{ParamError, Params};

/// Largest state dimension of any model; smaller states are zero-padded.
pub const MAX_STATES: usize = 6;

/// A model state, zero-padded to [`MAX_STATES`] (fixed size keeps stepping allocation-free).
pub type State = SVector<f64, MAX_STATES>;

/// The six balance models of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum ModelKind {
    /// Nonlinear inverted pendulum of fixed length on a foot (Hemami 1977).
    Ip,
    /// Linear inverted pendulum (Kajita 1991).
    Lipm,
    /// Two-mass inverted pendulum: main mass plus the swing leg at the swing ankle (Albert 2003).
    Tmipm,
    /// Multiple-mass inverted pendulum: thigh, shin and foot of the swing leg (Albert 2003).
    Mmipm,
    /// Linear inverted pendulum plus flywheel (Pratt 2006).
    Lippfm,
    /// Enhanced LIPPFM: pendulum with mass and inertia, flywheel on top (Kasaei 2017).
    Elippfm,
}

impl ModelKind {
    /// Every model, in the paper's order.
    pub const ALL: [ModelKind; 6] = [
        ModelKind::Ip,
        ModelKind::Lipm,
        ModelKind::Tmipm,
        ModelKind::Mmipm,
        ModelKind::Lippfm,
        ModelKind::Elippfm,
    ];

    /// Short lower-case name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Ip => "ip",
            ModelKind::Lipm => "lipm",
            ModelKind::Tmipm => "tmipm",
            ModelKind::Mmipm => "mmipm",
            ModelKind::Lippfm => "lippfm",
            ModelKind::Elippfm => "elippfm",
        }
    }

    /// The paper's name, also the FMU model identifier.
    pub fn display_name(self) -> &'static str {
        match self {
            ModelKind::Ip => "IP",
            ModelKind::Lipm => "LIPM",
            ModelKind::Tmipm => "TMIPM",
            ModelKind::Mmipm => "MMIPM",
            ModelKind::Lippfm => "LIPPFM",
            ModelKind::Elippfm => "ELIPPFM",
        }
    }

    /// Which actuators the model has.
    pub fn capabilities(self) -> Capabilities {
        match self {
            ModelKind::Lippfm => Capabilities {
                flywheel: true,
                height: false,
            },
            ModelKind::Elippfm => Capabilities {
                flywheel: true,
                height: true,
            },
            _ => Capabilities {
                flywheel: false,
                height: false,
            },
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.display_name())
    }
}

/// An unknown model name on the command line or in a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown model `{0}`; expected one of ip, lipm, tmipm, mmipm, lippfm, elippfm")]
pub struct UnknownModel(pub String);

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

/// Actuators beyond the ankle (every model has a CoP input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Capabilities {
    /// Has a flywheel/hip torque input and flywheel states.
    pub flywheel: bool,
    /// Has a vertical COM acceleration input and height states.
    pub height: bool,
}

/// Inputs of every model; inputs a model lacks are ignored by it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Input {
    /// CoP (ZMP) in m, stance-ankle frame, within the foot.
    pub cop: f64,
    /// Flywheel/hip torque in N m, positive pitches the flywheel forward (pushes the COM back).
    pub tau_w: f64,
    /// Vertical COM acceleration in m/s^2.
    pub zdd: f64,
    /// External horizontal push force on the (main) COM in N, positive forward.
    pub push: f64,
}

/// What every model reports about a state under an input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Outputs {
    /// Horizontal position of the whole robot's COM in m.
    pub x: f64,
    /// Horizontal COM velocity in m/s.
    pub xd: f64,
    /// COM height in m.
    pub z: f64,
    /// Vertical COM velocity in m/s.
    pub zd: f64,
    /// ZMP (= CoP for these models) in m.
    pub zmp: f64,
    /// Capture point (DCM) in m.
    pub cp: f64,
    /// Centroidal moment pivot in m.
    pub cmp: f64,
    /// Flywheel angle in rad (relative to the pendulum for the Enhanced LIPPFM), 0 without one.
    pub theta_w: f64,
    /// Flywheel rate in rad/s.
    pub theta_w_dot: f64,
}

/// The linear (LIPM-equivalent) view of a model that the capture-point law needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LipmEquivalent {
    /// Natural frequency in 1/s with the flywheel free (torque an input).
    pub omega: f64,
    /// Natural frequency in 1/s with the hip locked (flywheel rigid with the body); differs from
    /// `omega` only for the Enhanced LIPPFM, whose flywheel then adds its inertia to the pendulum.
    pub omega_locked: f64,
    /// Mass in kg whose weight turns flywheel torque into a CMP shift.
    pub mass: f64,
}

/// A model state variable's name, unit and meaning (for variable tables and files).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateVar {
    /// Structured name.
    pub name: &'static str,
    /// Unit symbol.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
}

/// Positions of the flywheel and height sub-states in a model's state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StateLayout {
    /// Index of the flywheel angle; its rate follows it.
    pub flywheel: Option<usize>,
    /// Index of the height excursion; its rate follows it.
    pub height: Option<usize>,
}

/// Behaviour shared by the six models. Implementors are plain data (parameters only).
pub trait BalanceModel {
    /// The state variables, in state-vector order.
    fn states(&self) -> &'static [StateVar];
    /// Where the flywheel and height states sit.
    fn layout(&self) -> StateLayout {
        StateLayout::default()
    }
    /// State for a COM position `x0` (m) and velocity `xd0` (m/s), everything else at rest.
    fn initial_state(&self, x0: f64, xd0: f64) -> State;
    /// Time derivative of the state under the input.
    fn derivative(&self, s: &State, u: &Input) -> State;
    /// Outputs of a state under an input.
    fn outputs(&self, s: &State, u: &Input) -> Outputs;
    /// The LIPM-equivalent frequency, offset and mass.
    fn lipm(&self) -> LipmEquivalent;
}

/// One of the six models with its parameters: static dispatch over the shared interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// See [`Ip`].
    Ip(Ip),
    /// See [`Lipm`].
    Lipm(Lipm),
    /// See [`Tmipm`].
    Tmipm(Tmipm),
    /// See [`Mmipm`].
    Mmipm(Mmipm),
    /// See [`Lippfm`].
    Lippfm(Lippfm),
    /// See [`Elippfm`].
    Elippfm(Elippfm),
}

macro_rules! dispatch {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            Model::Ip($m) => $e,
            Model::Lipm($m) => $e,
            Model::Tmipm($m) => $e,
            Model::Mmipm($m) => $e,
            Model::Lippfm($m) => $e,
            Model::Elippfm($m) => $e,
        }
    };
}

impl Model {
    /// Builds a model from validated parameters.
    pub fn new(kind: ModelKind, p: &Params) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(match kind {
            ModelKind::Ip => Model::Ip(Ip::new(p)),
            ModelKind::Lipm => Model::Lipm(Lipm::new(p)),
            ModelKind::Tmipm => Model::Tmipm(Tmipm::new(p)),
            ModelKind::Mmipm => Model::Mmipm(Mmipm::new(p)),
            ModelKind::Lippfm => Model::Lippfm(Lippfm::new(p)),
            ModelKind::Elippfm => Model::Elippfm(Elippfm::new(p)),
        })
    }

    /// Which model this is.
    pub fn kind(&self) -> ModelKind {
        match self {
            Model::Ip(_) => ModelKind::Ip,
            Model::Lipm(_) => ModelKind::Lipm,
            Model::Tmipm(_) => ModelKind::Tmipm,
            Model::Mmipm(_) => ModelKind::Mmipm,
            Model::Lippfm(_) => ModelKind::Lippfm,
            Model::Elippfm(_) => ModelKind::Elippfm,
        }
    }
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
}
