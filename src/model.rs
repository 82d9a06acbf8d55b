//! The balance-model interface every model implements: state, inputs, outputs, capabilities, and
//! the descriptor ([`ModelInfo`]) the registry in [`crate::models`] reads.
//!
//! Conventions (sagittal plane): x forward from the stance ankle, z up, angles positive when the
//! body pitches forward. The CoP `p` is confined to the foot, `omega` is the model's LIPM-equivalent
//! natural frequency, the capture point (DCM) is `xi = x + xdot/omega` and the CMP is
//! `c = p + tau_w/(m g)`, so that `xi_dot = omega (xi - c)` for every LIPM-type model.
//! This module knows nothing about integration, controllers, files or FMI, nor which models exist.

use nalgebra::SVector;
use serde::Serialize;

use crate::params::Params;

/// Largest state dimension of any model; smaller states are zero-padded.
pub const MAX_STATES: usize = 6;

/// A model state, zero-padded to [`MAX_STATES`] (fixed size keeps stepping allocation-free).
pub type State = SVector<f64, MAX_STATES>;

/// Actuators beyond the ankle (every model has a CoP input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Capabilities {
    /// Has a flywheel/hip torque input and flywheel states.
    pub flywheel: bool,
    /// Has a vertical COM acceleration input and height states.
    pub height: bool,
}

impl Capabilities {
    /// The ankle only.
    pub const NONE: Capabilities = Capabilities {
        flywheel: false,
        height: false,
    };
    /// Ankle and flywheel (hip).
    pub const FLYWHEEL: Capabilities = Capabilities {
        flywheel: true,
        height: false,
    };
    /// Ankle, flywheel (hip) and vertical COM acceleration (height).
    pub const FLYWHEEL_AND_HEIGHT: Capabilities = Capabilities {
        flywheel: true,
        height: true,
    };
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
    pub si_unit: &'static str,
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

/// A model drawn as it is, in the sagittal plane of its outputs (x forward, z up, the stance
/// ankle at the origin): where its masses, links and flywheel are in one pose. Recordings draw
/// it in 3D; nothing here feeds back into the dynamics.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// Point masses: what it is, where `(x, z)` in m, and its mass in kg.
    pub masses: Vec<(&'static str, (f64, f64), f64)>,
    /// Links as polylines of `(x, z)` points in m: legs and rods, massless ones included.
    pub links: Vec<Vec<(f64, f64)>>,
    /// The flywheel (the upper body), if the model has one.
    pub flywheel: Option<Flywheel>,
}

/// A flywheel drawn as the rod-like torso its inertia stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flywheel {
    /// Centre `(x, z)` in m.
    pub centre: (f64, f64),
    /// Angle from the vertical in rad, absolute (world frame).
    pub angle: f64,
    /// Length in m of a uniform rod of the flywheel's mass and inertia (`sqrt(12 I / m)`).
    pub length: f64,
}

impl Flywheel {
    /// A flywheel of mass `mass` (kg) and inertia `inertia` (kg m^2) about its centre.
    pub fn new(centre: (f64, f64), angle: f64, mass: f64, inertia: f64) -> Self {
        Self {
            centre,
            angle,
            length: (12.0 * inertia / mass.max(1e-9)).sqrt(),
        }
    }
}

/// Behaviour shared by every model. Implementors are plain data (parameters only).
pub trait BalanceModel {
    /// The state variables, in state-vector order.
    fn states(&self) -> &'static [StateVar];
    /// Where the flywheel and height states sit.
    fn layout(&self) -> StateLayout {
        StateLayout::default()
    }
    /// State for a COM position `x0` (m) and velocity `xd0` (m/s), everything else at rest.
    fn initial_state(&self, x0: f64, xd0: f64) -> State;
    /// Time derivative of the state under the input. Entries past [`BalanceModel::states`]
    /// stay zero (the padding): the integrator steps only the model's own states
    /// ([`crate::integrate::rk4`]; checked for every registered model by `tests/registry.rs`).
    fn derivative(&self, s: &State, u: &Input) -> State;
    /// Outputs of a state under an input.
    fn outputs(&self, s: &State, u: &Input) -> Outputs;
    /// The LIPM-equivalent frequency, offset and mass.
    fn lipm(&self) -> LipmEquivalent;
    /// Inertia in kg m^2 that hip torque accelerates, as capture-point theory (Pratt's flywheel
    /// widening) sees it; 0 without a flywheel.
    fn hip_inertia(&self) -> f64 {
        0.0
    }
    /// The model drawn in the pose its outputs `out` describe. By default the whole mass at the
    /// COM on a massless leg from the ankle (the LIPM's picture).
    fn figure(&self, out: &Outputs) -> Figure {
        Figure {
            masses: vec![("mass", (out.x, out.z), self.lipm().mass)],
            links: vec![vec![(0.0, 0.0), (out.x, out.z)]],
            flywheel: None,
        }
    }
}

/// What the registry records about a model beside its equations. Every fact here is stated once,
/// in the model's own file, and read by parsing, help and error texts, FMU descriptions, the
/// study's theory, the fall monitor, the walking engine and saved states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelInfo {
    /// Short lower-case name for the command line and file names (`lipm`).
    pub name: &'static str,
    /// The paper's name, also the FMU model identifier, so a C identifier (`LIPM`).
    pub display_name: &'static str,
    /// One line: what the model is and whose (the FMU's `description`).
    pub summary: &'static str,
    /// Actuators beyond the ankle.
    pub capabilities: Capabilities,
    /// The model's number in saved FMU states: part of a file format, never renumbered or
    /// reused. The paper's models are 0-5; 6 is the walking engine's unit tag.
    pub tag: u8,
    /// The capture point of the outputs is exact (linear dynamics). When false it is a
    /// linearisation: the study's ankle band is an approximation and the fall monitor gives the
    /// capture point [`crate::run::NONLINEAR_REACH_MARGIN`] more room before declaring a fall.
    pub linear: bool,
    /// The flywheel angle is a hip angle relative to the pendulum (the Enhanced LIPPFM): without
    /// the hip strategy a servo must lock it, and Pratt's widening (derived for an absolute
    /// flywheel) is only an approximation.
    pub relative_hip: bool,
}

/// A model type the registry can list: its descriptor and its constructor. Implemented in the
/// model's own file.
pub trait RegisteredModel: BalanceModel + Copy {
    /// The descriptor.
    const INFO: ModelInfo;
    /// The model with its parameters taken from a validated table.
    fn from_params(p: &Params) -> Self;
}
