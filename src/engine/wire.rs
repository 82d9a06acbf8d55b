//! The walking engine's saved state: the [`Wire`] form of every engine type, in the one codec
//! of [`crate::codec`].
//!
//! Derived data is not stored but rebuilt on decoding: the plant model from its kind and the
//! core parameters, the preview gains from the configuration (the same computation gives the
//! same bits). A snapshot starts with the magic `IPMWALK` and a format version byte.

use super::config::EngineConfig;
use super::controller::{ControllerOutputs, PendingCommands, WalkingController};
use super::engine::{EngineOutputs, Plant, TickStart, WalkingEngine};
use super::estimator::{AxisFilter, Estimator, EstimatorConfig, XorShift64};
use super::footsteps::{Clamp, ClampReport, Foothold, FootstepPlan, Step};
use super::ik::LegJoints;
use super::plant::{InternalPlant, PlantCommand, PlantState};
use super::preview::{PreviewAxis, PreviewGains};
use super::recovery::{RecoverySet, StrategyEvent};
use super::state_machine::StateMachine;
use super::support::Vec2;
use super::swing::{Quintic, SwingTrajectory};
use crate::codec::{wire_struct, CodecError, Reader, Wire, Writer};
use crate::models::{Model, ModelKind};
use crate::params::Params;
use std::sync::Arc;

/// Magic and format version at the start of every snapshot.
const MAGIC: &[u8; 8] = b"IPMWALK\x02";

impl Wire for ModelKind {
    fn put(&self, w: &mut Writer) {
        w.u8(self.info().tag);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let tag = r.u8("")?;
        ModelKind::from_tag(tag)
            .ok_or_else(|| CodecError::invalid("", format!("unknown model tag {tag}")))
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
    planned,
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

impl Wire for InternalPlant {
    fn put(&self, w: &mut Writer) {
        self.model.kind().put(w);
        self.states.put(w);
        self.anchor.put(w);
        self.applied.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        // The model's parameters are the engine's; the engine fixes them up after decoding.
        let kind: ModelKind = r.get("model")?;
        let model = Model::new(kind, &Params::default())
            .map_err(|e| CodecError::invalid("model", e.to_string()))?;
        Ok(Self {
            model,
            states: r.get("states")?,
            anchor: r.get("anchor")?,
            applied: r.get("applied")?,
        })
    }
}

impl Wire for Plant {
    fn put(&self, w: &mut Writer) {
        match self {
            Plant::Internal(p) => {
                w.u8(0);
                p.put(w);
            }
            Plant::External(s) => {
                w.u8(1);
                s.put(w);
            }
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        match r.u8("plant")? {
            0 => Ok(Plant::Internal(r.get("internal")?)),
            1 => Ok(Plant::External(r.get("external")?)),
            t => Err(CodecError::invalid(
                "plant",
                format!("unknown plant code {t}"),
            )),
        }
    }
}

impl Wire for WalkingController {
    fn put(&self, w: &mut Writer) {
        self.config.put(w);
        self.params.put(w);
        self.omega.put(w);
        self.mass.put(w);
        self.hip_accel.put(w);
        self.hip_lock.put(w);
        self.sm.put(w);
        self.plan.put(w);
        self.command.put(w);
        self.stop_pending.put(w);
        self.feet.put(w);
        self.stand_point.put(w);
        self.swing.put(w);
        self.swing_foot.put(w);
        self.swinging.put(w);
        self.preview.put(w);
        self.last_preview.put(w);
        self.next_preview.put(w);
        self.last_time.put(w);
        self.strategy.put(w);
        self.step_latched.put(w);
        self.last_event.put(w);
        self.events.put(w);
        self.clamps.put(w);
        self.last_clamp.put(w);
        self.out.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let config: EngineConfig = r.get("config")?;
        let params: Params = r.get("params")?;
        let omega: f64 = r.get("omega")?;
        let design = WalkingController::design(&config, &params, omega);
        let gains = PreviewGains::new(design)
            .map_err(|e| CodecError::invalid("preview design", e.to_string()))?;
        let gains = Arc::new(gains);
        Ok(Self {
            config,
            params,
            gains,
            omega,
            mass: r.get("mass")?,
            hip_accel: r.get("hip_accel")?,
            hip_lock: r.get("hip_lock")?,
            sm: r.get("sm")?,
            plan: r.get("plan")?,
            command: r.get("command")?,
            stop_pending: r.get("stop_pending")?,
            feet: r.get("feet")?,
            stand_point: r.get("stand_point")?,
            swing: r.get("swing")?,
            swing_foot: r.get("swing_foot")?,
            swinging: r.get("swinging")?,
            preview: r.get("preview")?,
            last_preview: r.get("last_preview")?,
            next_preview: r.get("next_preview")?,
            last_time: r.get("last_time")?,
            strategy: r.get("strategy")?,
            step_latched: r.get("step_latched")?,
            last_event: r.get("last_event")?,
            events: r.get("events")?,
            clamps: r.get("clamps")?,
            last_clamp: r.get("last_clamp")?,
            out: r.get("out")?,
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
        let mut w = Writer::with_capacity(8192);
        w.raw(MAGIC);
        self.put(&mut w);
        w.0
    }

    /// Restores an engine from [`WalkingEngine::to_bytes`]; equal (`==`) to the original.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CodecError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(CodecError::invalid(
                "engine snapshot",
                "not an ipm walking-engine snapshot of this format version (bad magic)",
            ));
        }
        let mut r = Reader::at(bytes, MAGIC.len());
        let mut engine: WalkingEngine = r.get("engine")?;
        r.finish("the engine")?;
        if let Plant::Internal(p) = &mut engine.plant {
            p.model = Model::new(p.model.kind(), &engine.controller.params)
                .map_err(|e| CodecError::invalid("engine.plant.model", e.to_string()))?;
        }
        Ok(engine)
    }
}
