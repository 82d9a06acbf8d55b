//! The walking state machine of the paper's Fig. 1: Idle, Initialize, SingleSupport,
//! DoubleSupport, with its timer.
//!
//! Timer: `t = now - origin` in s. In Initialize `t` runs over `[0, T_init)`; for a walking step
//! it runs over `[0, T_ss + T_ds)`, single support for `t < T_ss` and double support after, and
//! it resets (the origin moves on by exactly `T_ss + T_ds`, so the schedule never drifts with
//! the tick) when it reaches `T_ss + T_ds` (paper-notes item 1).
//!
//! Guards (checked once per tick, at most one transition per guard and tick):
//! - Idle -> Initialize: a start command is pending.
//! - Initialize -> SingleSupport: `t >= T_init` (the COM has moved onto the first support foot).
//! - SingleSupport -> DoubleSupport: `t >= T_ss` (swing foot touch-down).
//! - DoubleSupport -> SingleSupport: `t >= T_ss + T_ds` and the step was not the closing one.
//! - DoubleSupport -> Idle: `t >= T_ss + T_ds` after the closing step (a stop was commanded).
//!
//! Time comparisons allow 1e-9 s so that a phase of a whole number of ticks ends on its tick.

// The codes are stable: variable tables and saved states use them.
crate::codec::stable_codes! {
    /// The four states.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    pub enum WalkState {
        /// Standing on both feet, no walking trajectories.
        #[default]
        Idle = 0,
        /// Shifting the COM from between the feet onto the first support foot.
        Initialize = 1,
        /// One foot on the ground, the other swinging.
        SingleSupport = 2,
        /// Both feet on the ground, the ZMP moving to the next support foot.
        DoubleSupport = 3,
    }
}

impl WalkState {
    /// Name for logs and string outputs.
    pub fn name(self) -> &'static str {
        match self {
            WalkState::Idle => "idle",
            WalkState::Initialize => "initialize",
            WalkState::SingleSupport => "single_support",
            WalkState::DoubleSupport => "double_support",
        }
    }
}

/// What happened in one update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Idle -> Initialize.
    Started,
    /// Initialize -> SingleSupport: the first swing foot lifts off.
    LiftOff,
    /// DoubleSupport -> SingleSupport: the step is done, the timer reset, the next swing foot
    /// lifts off.
    NextStep,
    /// SingleSupport -> DoubleSupport: the swing foot touches down.
    TouchDown,
    /// DoubleSupport -> Idle after the closing step.
    Stopped,
}

/// Durations the guards need for the current phase, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseDurations {
    /// Initialize duration `T_init`.
    pub t_init: f64,
    /// Current step's `T_ss`.
    pub t_ss: f64,
    /// Current step's `T_ds`.
    pub t_ds: f64,
    /// Whether the current step is the closing step of a stop.
    pub closing: bool,
}

const EPS: f64 = 1e-9;

/// State, timer origin and step counter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateMachine {
    /// Current state.
    pub state: WalkState,
    /// Engine time at which the timer was last reset, s.
    pub origin: f64,
    /// Steps completed since the engine was created.
    pub steps_done: u64,
    /// A start command waiting for Idle.
    pub start_pending: bool,
}

impl StateMachine {
    /// The timer `t` at engine time `now`, s.
    pub fn timer(&self, now: f64) -> f64 {
        now - self.origin
    }

    /// Applies at most one transition for time `now` and returns it.
    pub fn update(&mut self, now: f64, d: &PhaseDurations) -> Option<Transition> {
        let t = self.timer(now);
        match self.state {
            WalkState::Idle if self.start_pending => {
                self.start_pending = false;
                self.state = WalkState::Initialize;
                self.origin = now;
                Some(Transition::Started)
            }
            WalkState::Idle => None,
            WalkState::Initialize if t >= d.t_init - EPS => {
                self.state = WalkState::SingleSupport;
                self.origin += d.t_init;
                Some(Transition::LiftOff)
            }
            WalkState::SingleSupport if t >= d.t_ss - EPS => {
                self.state = WalkState::DoubleSupport;
                Some(Transition::TouchDown)
            }
            WalkState::DoubleSupport if t >= d.t_ss + d.t_ds - EPS => {
                self.origin += d.t_ss + d.t_ds;
                self.steps_done += 1;
                if d.closing {
                    self.state = WalkState::Idle;
                    Some(Transition::Stopped)
                } else {
                    self.state = WalkState::SingleSupport;
                    Some(Transition::NextStep)
                }
            }
            _ => None,
        }
    }
}
