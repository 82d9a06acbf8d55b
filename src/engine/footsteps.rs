//! Footstep planner: the paper's step `{L_sx, L_sy, T_ss, T_ds}` (Eq. 2), alternating feet and
//! the limits on step length, width and timing, enforced with a reported [`ClampReport`].
//!
//! A step's `L_sx` is the forward advance of the body per step and `L_sy` its leftward advance
//! (m); the swing foot lands at `f_{i+1} = f_i + (L_sx, s W + L_sy)` with `W` the nominal distance
//! between the feet and `s = +1` when the landing foot is the left one. The lateral distance
//! between consecutive footholds must stay within `[min_foot_distance, max_foot_distance]`
//! (feet never cross or collide). Every value a limit changes is reported, never silently: the
//! functions return a [`ClampReport`] and [`ClampReport::warn`] logs it with `tracing::warn!`.

use super::support::{Foot, Vec2};

/// One step of the paper's Eq. 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Forward advance per step `L_sx`, m.
    pub l_sx: f64,
    /// Leftward advance per step `L_sy`, m (added to the nominal foot separation).
    pub l_sy: f64,
    /// Single-support duration `T_ss`, s.
    pub t_ss: f64,
    /// Double-support duration `T_ds`, s.
    pub t_ds: f64,
}

impl Step {
    /// Step period `T_ss + T_ds`, s.
    pub fn period(&self) -> f64 {
        self.t_ss + self.t_ds
    }
}

/// Limits on steps (all m or s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimits {
    /// Largest `|L_sx|` of a commanded step, m.
    pub max_step_x: f64,
    /// Largest `|L_sy|` of a commanded step, m.
    pub max_step_y: f64,
    /// Smallest lateral distance between consecutive footholds, m.
    pub min_foot_distance: f64,
    /// Largest lateral distance between consecutive footholds, m.
    pub max_foot_distance: f64,
    /// Largest forward or backward reach of a recovery step from the stance ankle, m.
    pub max_recovery_x: f64,
    /// Shortest and longest single support, s.
    pub t_ss_range: (f64, f64),
    /// Shortest and longest double support, s.
    pub t_ds_range: (f64, f64),
}

/// One value a limit changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clamp {
    /// The value asked for (may be NaN for a rejected value).
    pub requested: f64,
    /// The value used.
    pub applied: f64,
}

/// Which requested values were changed by a limit, and whether a request was rejected outright.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClampReport {
    /// A non-finite value: the whole request was ignored and the previous one kept.
    pub rejected: bool,
    /// `L_sx` clamped to `+-max_step_x`.
    pub l_sx: Option<Clamp>,
    /// `L_sy` clamped to `+-max_step_y`.
    pub l_sy: Option<Clamp>,
    /// `T_ss` clamped to its range.
    pub t_ss: Option<Clamp>,
    /// `T_ds` clamped to its range.
    pub t_ds: Option<Clamp>,
    /// Lateral distance between footholds clamped (m, requested vs applied distance).
    pub foot_distance: Option<Clamp>,
    /// Forward reach of a recovery step clamped (m, relative to the stance ankle).
    pub reach_x: Option<Clamp>,
}

impl ClampReport {
    /// Whether anything was clamped or rejected.
    pub fn any(&self) -> bool {
        self.rejected
            || self.l_sx.is_some()
            || self.l_sy.is_some()
            || self.t_ss.is_some()
            || self.t_ds.is_some()
            || self.foot_distance.is_some()
            || self.reach_x.is_some()
    }

    /// Keeps every clamp of `other` in `self` (the later one wins per field).
    pub fn merge(&mut self, other: &ClampReport) {
        self.rejected |= other.rejected;
        let pick = |a: &mut Option<Clamp>, b: Option<Clamp>| {
            if b.is_some() {
                *a = b;
            }
        };
        pick(&mut self.l_sx, other.l_sx);
        pick(&mut self.l_sy, other.l_sy);
        pick(&mut self.t_ss, other.t_ss);
        pick(&mut self.t_ds, other.t_ds);
        pick(&mut self.foot_distance, other.foot_distance);
        pick(&mut self.reach_x, other.reach_x);
    }

    /// Logs every clamp with `tracing::warn!` (nothing when nothing was clamped).
    pub fn warn(&self, context: &str) {
        if self.rejected {
            tracing::warn!("{context}: non-finite request rejected, previous command kept");
        }
        for (name, c) in [
            ("L_sx", self.l_sx),
            ("L_sy", self.l_sy),
            ("T_ss", self.t_ss),
            ("T_ds", self.t_ds),
            ("foot distance", self.foot_distance),
            ("recovery reach x", self.reach_x),
        ] {
            if let Some(c) = c {
                tracing::warn!("{context}: {name} {} clamped to {}", c.requested, c.applied);
            }
        }
    }
}

fn clamp_field(value: f64, lo: f64, hi: f64) -> (f64, Option<Clamp>) {
    let applied = value.clamp(lo, hi);
    (
        applied,
        (applied != value).then_some(Clamp {
            requested: value,
            applied,
        }),
    )
}

/// Checks a commanded step against the limits: a non-finite field rejects the whole step
/// (`None`), out-of-range fields are clamped. Always returns what was done.
pub fn validate_step(requested: Step, limits: &StepLimits) -> (Option<Step>, ClampReport) {
    let mut report = ClampReport::default();
    let fields = [
        requested.l_sx,
        requested.l_sy,
        requested.t_ss,
        requested.t_ds,
    ];
    if fields.iter().any(|v| !v.is_finite()) {
        report.rejected = true;
        return (None, report);
    }
    let (l_sx, c) = clamp_field(requested.l_sx, -limits.max_step_x, limits.max_step_x);
    report.l_sx = c;
    let (l_sy, c) = clamp_field(requested.l_sy, -limits.max_step_y, limits.max_step_y);
    report.l_sy = c;
    let (t_ss, c) = clamp_field(requested.t_ss, limits.t_ss_range.0, limits.t_ss_range.1);
    report.t_ss = c;
    let (t_ds, c) = clamp_field(requested.t_ds, limits.t_ds_range.0, limits.t_ds_range.1);
    report.t_ds = c;
    (
        Some(Step {
            l_sx,
            l_sy,
            t_ss,
            t_ds,
        }),
        report,
    )
}

/// A support foot on the ground: which foot, and its ankle position (world, m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Foothold {
    /// Which foot.
    pub foot: Foot,
    /// Ankle position on the ground, m.
    pub pos: Vec2,
}

/// The foothold after `current` for `step`: the other foot, `L_sx` ahead, `W + L_sy` to its
/// side, with the lateral distance clamped to `[min_foot_distance, max_foot_distance]`.
pub fn next_foothold(
    current: Foothold,
    step: &Step,
    width: f64,
    limits: &StepLimits,
) -> (Foothold, ClampReport) {
    let foot = current.foot.other();
    let side = foot.side();
    let wanted = width + side * step.l_sy;
    let (dist, c) = clamp_field(wanted, limits.min_foot_distance, limits.max_foot_distance);
    let report = ClampReport {
        foot_distance: c,
        ..ClampReport::default()
    };
    let pos = Vec2::new(current.pos.x + step.l_sx, current.pos.y + side * dist);
    (Foothold { foot, pos }, report)
}

/// The foothold beside `current` at the nominal separation (a closing step that ends a walk).
pub fn closing_foothold(current: Foothold, width: f64) -> Foothold {
    let foot = current.foot.other();
    Foothold {
        foot,
        pos: Vec2::new(current.pos.x, current.pos.y + foot.side() * width),
    }
}

/// A recovery foothold for `foot` at `desired`, kept within reach of the `stance` ankle:
/// forward reach `+-max_recovery_x`, lateral distance in `[min_foot_distance, max_foot_distance]`
/// on the swing foot's own side.
pub fn recovery_foothold(
    stance: Foothold,
    foot: Foot,
    desired: Vec2,
    limits: &StepLimits,
) -> (Foothold, ClampReport) {
    let mut report = ClampReport::default();
    let dx = desired.x - stance.pos.x;
    let (dx, c) = clamp_field(dx, -limits.max_recovery_x, limits.max_recovery_x);
    report.reach_x = c;
    let side = foot.side();
    let lateral = side * (desired.y - stance.pos.y);
    let (lateral, c) = clamp_field(lateral, limits.min_foot_distance, limits.max_foot_distance);
    report.foot_distance = c;
    let pos = Vec2::new(stance.pos.x + dx, stance.pos.y + side * lateral);
    (Foothold { foot, pos }, report)
}

/// Length of a [`FootstepPlan`]: enough footholds to cover the preview horizon with the
/// shortest allowed steps (`12 x 0.12 s`).
pub const PLAN_LEN: usize = 12;

/// The footholds ahead. `footholds[0]` supports the current step, `footholds[k]` step k; the
/// swing foot of step k lands on `footholds[k + 1]`. `steps[k]` is step k's timing.
/// With `closing`, step `len - 2` is the closing step and `footholds[len - 1]` the last foothold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootstepPlan {
    /// Support footholds, world frame.
    pub footholds: [Foothold; PLAN_LEN],
    /// Timing (and the command it came from) of each step.
    pub steps: [Step; PLAN_LEN],
    /// Number of valid entries.
    pub len: usize,
    /// Whether the plan ends with a closing step (a stop was commanded).
    pub closing: bool,
}

impl FootstepPlan {
    /// A plan starting on `first` with every later step from `command`.
    pub fn new(
        first: Foothold,
        command: Step,
        width: f64,
        limits: &StepLimits,
        stopping: bool,
    ) -> (Self, ClampReport) {
        let mut plan = Self {
            footholds: [first; PLAN_LEN],
            steps: [command; PLAN_LEN],
            len: 1,
            closing: false,
        };
        let report = plan.replan_from(1, command, width, limits, stopping);
        (plan, report)
    }

    /// Regenerates footholds `first..` (and the timing of steps `first - 1..` when not yet
    /// begun, handled by the caller) from `command`; with `stopping`, foothold `first` is a
    /// closing foothold and the plan ends there.
    pub fn replan_from(
        &mut self,
        first: usize,
        command: Step,
        width: f64,
        limits: &StepLimits,
        stopping: bool,
    ) -> ClampReport {
        let first = first.clamp(1, PLAN_LEN - 1).min(self.len);
        let mut report = ClampReport::default();
        if stopping {
            self.footholds[first] = closing_foothold(self.footholds[first - 1], width);
            self.steps[first] = command;
            self.len = first + 1;
            self.closing = true;
            return report;
        }
        for k in first..PLAN_LEN {
            let (f, r) = next_foothold(self.footholds[k - 1], &command, width, limits);
            report.merge(&r);
            self.footholds[k] = f;
            self.steps[k] = command;
        }
        self.len = PLAN_LEN;
        self.closing = false;
        report
    }

    /// Drops the finished step 0 and, unless closing, appends steps from `command`.
    pub fn advance(&mut self, command: Step, width: f64, limits: &StepLimits) -> ClampReport {
        if self.len <= 1 {
            return ClampReport::default();
        }
        self.footholds.copy_within(1.., 0);
        self.steps.copy_within(1.., 0);
        self.len -= 1;
        if self.closing {
            return ClampReport::default();
        }
        let (f, report) = next_foothold(self.footholds[self.len - 1], &command, width, limits);
        self.footholds[self.len] = f;
        self.steps[self.len] = command;
        self.len += 1;
        report
    }

    /// Where the ZMP goes during the double support of step k: the next foothold, or the
    /// midpoint of the feet after the closing step.
    pub fn zmp_destination(&self, k: usize) -> Vec2 {
        if k + 1 >= self.len {
            return self.footholds[self.len.saturating_sub(1)].pos;
        }
        if self.closing && k + 2 == self.len {
            return self.footholds[k].pos.midpoint(self.footholds[k + 1].pos);
        }
        self.footholds[k + 1].pos
    }

    /// Whether step k is the closing step.
    pub fn is_closing_step(&self, k: usize) -> bool {
        self.closing && k + 2 == self.len
    }
}
