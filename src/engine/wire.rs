//! Bit-exact snapshots of the engine state: a small binary codec.
//!
//! Every value is written in a fixed order, little-endian; `f64` as its IEEE-754 bits (so NaN
//! payloads and signed zeros survive), enums as one-byte codes, `Option` as a presence byte.
//! Derived data is not stored but rebuilt on decoding: the plant model from its kind and the
//! core parameters, the preview gains from the configuration (the same computation gives the
//! same bits). A snapshot starts with the magic `IPMWALK` and a format version byte.

use super::config::{EngineConfig, PlantKind};
use super::controller::{ControllerOutputs, PendingCommands, WalkingController};
use super::engine::{EngineOutputs, Plant, TickStart, WalkingEngine};
pub use super::error::WireError;
use super::estimator::{AxisFilter, Estimator, EstimatorConfig, XorShift64};
use super::footsteps::{Clamp, ClampReport, Foothold, FootstepPlan, Step};
use super::ik::LegJoints;
use super::plant::{InternalPlant, PlantCommand, PlantState};
use super::preview::{PreviewAxis, PreviewGains};
use super::recovery::{RecoverySet, Strategy, StrategyEvent};
use super::state_machine::{StateMachine, WalkState};
use super::support::{Foot, Vec2};
use super::swing::{Quintic, SwingTrajectory};
use crate::model::{Input, State, MAX_STATES};
use crate::models::{Model, ModelKind};
use crate::params::{Params, PARAMS};
use std::sync::Arc;

/// Magic and version at the start of every snapshot.
const MAGIC: &[u8; 8] = b"IPMWALK\x01";

/// Reads a snapshot front to back.
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader over `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes }
    }

    fn take_bytes<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        if self.bytes.len() < N {
            return Err(WireError::Truncated);
        }
        let (head, rest) = self.bytes.split_at(N);
        self.bytes = rest;
        let mut a = [0u8; N];
        a.copy_from_slice(head);
        Ok(a)
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len()
    }
}

/// A value with a fixed binary form.
pub trait Wire: Sized {
    /// Appends the value.
    fn put(&self, out: &mut Vec<u8>);
    /// Reads a value.
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError>;
}

impl Wire for f64 {
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_bits().to_le_bytes());
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(f64::from_bits(u64::from_le_bytes(r.take_bytes()?)))
    }
}

impl Wire for u64 {
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(u64::from_le_bytes(r.take_bytes()?))
    }
}

impl Wire for u8 {
    fn put(&self, out: &mut Vec<u8>) {
        out.push(*self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(r.take_bytes::<1>()?[0])
    }
}

impl Wire for bool {
    fn put(&self, out: &mut Vec<u8>) {
        out.push(u8::from(*self));
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        match u8::take(r)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(WireError::Invalid("bool")),
        }
    }
}

impl Wire for usize {
    fn put(&self, out: &mut Vec<u8>) {
        (*self as u64).put(out);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        usize::try_from(u64::take(r)?).map_err(|_| WireError::Invalid("length"))
    }
}

impl<T: Wire, const N: usize> Wire for [T; N] {
    fn put(&self, out: &mut Vec<u8>) {
        for v in self {
            v.put(out);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let mut v = Vec::with_capacity(N);
        for _ in 0..N {
            v.push(T::take(r)?);
        }
        v.try_into().map_err(|_| WireError::Invalid("array"))
    }
}

impl<T: Wire> Wire for Option<T> {
    fn put(&self, out: &mut Vec<u8>) {
        match self {
            None => out.push(0),
            Some(v) => {
                out.push(1);
                v.put(out);
            }
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        match u8::take(r)? {
            0 => Ok(None),
            1 => Ok(Some(T::take(r)?)),
            _ => Err(WireError::Invalid("option")),
        }
    }
}

macro_rules! wire_struct {
    ($t:ty { $($f:ident),* $(,)? }) => {
        impl Wire for $t {
            fn put(&self, out: &mut Vec<u8>) {
                $( Wire::put(&self.$f, out); )*
            }
            fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
                Ok(Self { $( $f: Wire::take(r)?, )* })
            }
        }
    };
}

macro_rules! wire_enum {
    ($t:ty { $($v:path = $c:literal),* $(,)? }) => {
        impl Wire for $t {
            fn put(&self, out: &mut Vec<u8>) {
                let code: u8 = match self { $( $v => $c, )* };
                out.push(code);
            }
            fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
                match u8::take(r)? {
                    $( $c => Ok($v), )*
                    _ => Err(WireError::Invalid(stringify!($t))),
                }
            }
        }
    };
}

wire_enum!(Foot { Foot::Left = 0, Foot::Right = 1 });
wire_enum!(WalkState {
    WalkState::Idle = 0,
    WalkState::Initialize = 1,
    WalkState::SingleSupport = 2,
    WalkState::DoubleSupport = 3,
});
wire_enum!(Strategy { Strategy::None = 0, Strategy::Ankle = 1, Strategy::Hip = 2, Strategy::Step = 3 });
wire_enum!(PlantKind { PlantKind::Internal = 0, PlantKind::External = 1 });
impl Wire for ModelKind {
    fn put(&self, out: &mut Vec<u8>) {
        out.push(self.info().tag);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        ModelKind::from_tag(u8::take(r)?).ok_or(WireError::Invalid("ModelKind"))
    }
}

wire_struct!(Vec2 { x, y });
wire_struct!(Foothold { foot, pos });
wire_struct!(Step {
    l_sx,
    l_sy,
    t_ss,
    t_ds
});
wire_struct!(FootstepPlan {
    footholds,
    steps,
    len,
    closing
});
wire_struct!(StateMachine {
    state,
    origin,
    steps_done,
    start_pending
});
wire_struct!(PreviewAxis { x, x_prev, u });
wire_struct!(Quintic { c, duration });
wire_struct!(SwingTrajectory {
    xy,
    t_begin,
    t_ss,
    height,
    target
});
wire_struct!(StrategyEvent { time, from, to });
wire_struct!(Clamp { requested, applied });
wire_struct!(ClampReport {
    rejected,
    l_sx,
    l_sy,
    t_ss,
    t_ds,
    foot_distance,
    reach_x
});
wire_struct!(LegJoints {
    hip_roll,
    hip_pitch,
    knee,
    ankle_pitch,
    ankle_roll
});
wire_struct!(ControllerOutputs {
    state,
    strategy,
    zmp_ref,
    zmp_preview,
    com_ref,
    com_ref_vel,
    cp_ref,
    cp,
    cop,
    tau,
    feet,
    swing,
    swinging,
    swing_foot,
    joints,
    ik_reachable,
});
wire_struct!(PendingCommands { run, walk });
wire_struct!(RecoverySet { ankle, hip, step });
wire_struct!(EngineConfig {
    model,
    plant,
    recovery,
    t_ss,
    t_ds,
    t_init,
    step_height,
    foot_separation,
    hip_offset,
    max_step_x,
    max_step_y,
    min_foot_distance,
    max_foot_distance,
    max_recovery_x,
    t_ss_min,
    t_ss_max,
    t_ds_min,
    t_ds_max,
    preview_dt,
    preview_horizon,
    preview_qe,
    preview_r,
    step_threshold,
    min_retarget_time,
    fall_distance,
    estimator,
    noise_seed,
    accel_noise,
    encoder_noise,
    knee_max,
    roll_max,
});
wire_struct!(EstimatorConfig {
    accel_noise,
    encoder_noise,
    position_noise
});
wire_struct!(AxisFilter { x, xd, p });
wire_struct!(XorShift64 { state });
wire_struct!(Estimator {
    config,
    rng,
    axes,
    last_velocity
});
wire_struct!(PlantState {
    pos,
    vel,
    z,
    zd,
    flywheel,
    flywheel_rate
});
wire_struct!(PlantCommand { cop, tau, anchor });
wire_struct!(Input {
    cop,
    tau_w,
    zdd,
    push
});
wire_struct!(EngineOutputs {
    time,
    com,
    com_vel,
    com_measured,
    com_vel_measured,
    zmp,
    cp,
    controller,
    fallen,
    clamps,
    strategy_events,
    steps_done,
});

impl Wire for Params {
    fn put(&self, out: &mut Vec<u8>) {
        PARAMS.len().put(out);
        for spec in PARAMS {
            spec.get(self).put(out);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        if usize::take(r)? != PARAMS.len() {
            return Err(WireError::Invalid("parameter table length"));
        }
        let mut p = Params::default();
        for spec in PARAMS {
            let v = f64::take(r)?;
            p.set(spec.name, v)
                .map_err(|_| WireError::Invalid("parameter value"))?;
        }
        Ok(p)
    }
}

impl Wire for State {
    fn put(&self, out: &mut Vec<u8>) {
        for v in self.iter() {
            v.put(out);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let a: [f64; MAX_STATES] = Wire::take(r)?;
        Ok(State::from_column_slice(&a))
    }
}

impl Wire for InternalPlant {
    fn put(&self, out: &mut Vec<u8>) {
        self.model.kind().put(out);
        self.states.put(out);
        self.anchor.put(out);
        self.applied.put(out);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        // The model's parameters are the engine's; the engine fixes them up after decoding.
        let kind = ModelKind::take(r)?;
        let model =
            Model::new(kind, &Params::default()).map_err(|_| WireError::Invalid("model"))?;
        Ok(Self {
            model,
            states: Wire::take(r)?,
            anchor: Wire::take(r)?,
            applied: Wire::take(r)?,
        })
    }
}

impl Wire for Plant {
    fn put(&self, out: &mut Vec<u8>) {
        match self {
            Plant::Internal(p) => {
                out.push(0);
                p.put(out);
            }
            Plant::External(s) => {
                out.push(1);
                s.put(out);
            }
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        match u8::take(r)? {
            0 => Ok(Plant::Internal(InternalPlant::take(r)?)),
            1 => Ok(Plant::External(PlantState::take(r)?)),
            _ => Err(WireError::Invalid("plant")),
        }
    }
}

impl Wire for WalkingController {
    fn put(&self, out: &mut Vec<u8>) {
        self.config.put(out);
        self.params.put(out);
        self.omega.put(out);
        self.mass.put(out);
        self.hip_accel.put(out);
        self.hip_lock.put(out);
        self.sm.put(out);
        self.plan.put(out);
        self.command.put(out);
        self.stop_pending.put(out);
        self.feet.put(out);
        self.stand_point.put(out);
        self.swing.put(out);
        self.swing_foot.put(out);
        self.swinging.put(out);
        self.preview.put(out);
        self.last_preview.put(out);
        self.next_preview.put(out);
        self.last_time.put(out);
        self.strategy.put(out);
        self.step_latched.put(out);
        self.last_event.put(out);
        self.events.put(out);
        self.clamps.put(out);
        self.last_clamp.put(out);
        self.out.put(out);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let config = EngineConfig::take(r)?;
        let params = Params::take(r)?;
        let omega = f64::take(r)?;
        let design = WalkingController::design(&config, &params, omega);
        let gains =
            Arc::new(PreviewGains::new(design).map_err(|_| WireError::Invalid("preview design"))?);
        Ok(Self {
            config,
            params,
            gains,
            omega,
            mass: Wire::take(r)?,
            hip_accel: Wire::take(r)?,
            hip_lock: Wire::take(r)?,
            sm: Wire::take(r)?,
            plan: Wire::take(r)?,
            command: Wire::take(r)?,
            stop_pending: Wire::take(r)?,
            feet: Wire::take(r)?,
            stand_point: Wire::take(r)?,
            swing: Wire::take(r)?,
            swing_foot: Wire::take(r)?,
            swinging: Wire::take(r)?,
            preview: Wire::take(r)?,
            last_preview: Wire::take(r)?,
            next_preview: Wire::take(r)?,
            last_time: Wire::take(r)?,
            strategy: Wire::take(r)?,
            step_latched: Wire::take(r)?,
            last_event: Wire::take(r)?,
            events: Wire::take(r)?,
            clamps: Wire::take(r)?,
            last_clamp: Wire::take(r)?,
            out: Wire::take(r)?,
        })
    }
}

wire_struct!(TickStart {
    controller,
    estimator,
    pending
});
wire_struct!(WalkingEngine {
    controller,
    plant,
    estimator,
    pending,
    tick_start,
    push,
    t0,
    steps,
    command,
    fallen,
    outputs
});

impl WalkingEngine {
    /// The whole engine state as bytes (see the module docs for the format).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(8192);
        out.extend_from_slice(MAGIC);
        self.put(&mut out);
        out
    }

    /// Restores an engine from [`WalkingEngine::to_bytes`]; equal (`==`) to the original.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, WireError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(WireError::Magic);
        }
        let mut r = Reader::new(&bytes[MAGIC.len()..]);
        let mut engine = WalkingEngine::take(&mut r)?;
        if r.remaining() != 0 {
            return Err(WireError::Trailing(r.remaining()));
        }
        if let Plant::Internal(p) = &mut engine.plant {
            p.model = Model::new(p.model.kind(), &engine.controller.params)
                .map_err(|_| WireError::Invalid("model"))?;
        }
        Ok(engine)
    }
}
