//! Reference ZMP: the paper's Eq. 3 with the double-support range corrected, and its timeline
//! over the preview horizon.
//!
//! Eq. 3 (paper-notes item 1): for step i with support foot `f_i` and next support `f_{i+1}`,
//! `r(t) = f_i` for `0 <= t < T_ss` and `r(t) = f_i + (f_{i+1} - f_i)(t - T_ss)/T_ds` for
//! `T_ss <= t < T_ss + T_ds`; the timer resets at `T_ss + T_ds`. The increment is written
//! `f_{i+1} - f_i` (sagittal and lateral; the printed `L_sx`, `L_sy` equal it only for a
//! straight sagittal walk, since laterally the next foot alternates sides). After the closing
//! step of a stop the ZMP goes to the midpoint of the feet instead of a next foot, and during
//! Initialize it moves linearly from between the feet onto the first support foot.

use super::footsteps::{FootstepPlan, PLAN_LEN};
use super::state_machine::WalkState;
use super::support::Vec2;

/// Eq. 3 (corrected) at step time `t` (s): world-frame ZMP reference, m. Times past
/// `T_ss + T_ds` give `f_next`; a zero `T_ds` jumps at `T_ss`.
pub fn reference(f_i: Vec2, f_next: Vec2, t_ss: f64, t_ds: f64, t: f64) -> Vec2 {
    if t < t_ss {
        return f_i;
    }
    let s = if t_ds > 0.0 {
        ((t - t_ss) / t_ds).clamp(0.0, 1.0)
    } else {
        1.0
    };
    f_i + (f_next - f_i) * s
}

/// One piece of the ZMP timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// Linear from `from` to `to` over `duration` s (Initialize).
    Ramp { from: Vec2, to: Vec2, duration: f64 },
    /// A walking step (Eq. 3).
    Step {
        support: Vec2,
        next: Vec2,
        t_ss: f64,
        t_ds: f64,
    },
}

impl Piece {
    fn duration(&self) -> f64 {
        match *self {
            Piece::Ramp { duration, .. } => duration,
            Piece::Step { t_ss, t_ds, .. } => t_ss + t_ds,
        }
    }

    fn at(&self, t: f64) -> Vec2 {
        match *self {
            Piece::Ramp { from, to, duration } => {
                let s = if duration > 0.0 {
                    (t / duration).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                from + (to - from) * s
            }
            Piece::Step {
                support,
                next,
                t_ss,
                t_ds,
            } => reference(support, next, t_ss, t_ds, t),
        }
    }
}

const MAX_PIECES: usize = PLAN_LEN + 1;

/// The ZMP reference from now on: pieces with their start times relative to now (the first
/// may have begun earlier), then a constant hold. Fixed size, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZmpTimeline {
    pieces: [(f64, Piece); MAX_PIECES],
    count: usize,
    hold: Vec2,
}

/// What the timeline is built from.
#[derive(Debug, Clone, Copy)]
pub struct TimelineInput<'a> {
    /// Current state.
    pub state: WalkState,
    /// State-machine timer now, s.
    pub timer: f64,
    /// Initialize duration, s.
    pub t_init: f64,
    /// Midpoint of the feet when standing (Idle hold and Initialize start), m.
    pub stand_point: Vec2,
    /// The footstep plan.
    pub plan: &'a FootstepPlan,
}

impl ZmpTimeline {
    /// Builds the timeline at the current instant.
    pub fn build(input: &TimelineInput<'_>) -> Self {
        let plan = input.plan;
        let dummy = (
            0.0,
            Piece::Ramp {
                from: Vec2::default(),
                to: Vec2::default(),
                duration: 0.0,
            },
        );
        let mut tl = Self {
            pieces: [dummy; MAX_PIECES],
            count: 0,
            hold: input.stand_point,
        };
        let mut start = -input.timer;
        match input.state {
            WalkState::Idle => return tl,
            WalkState::Initialize => {
                let ramp = Piece::Ramp {
                    from: input.stand_point,
                    to: plan.footholds[0].pos,
                    duration: input.t_init,
                };
                tl.push(start, ramp);
                start += input.t_init;
            }
            WalkState::SingleSupport | WalkState::DoubleSupport => {}
        }
        let last = plan.len.saturating_sub(1);
        for k in 0..last {
            let step = Piece::Step {
                support: plan.footholds[k].pos,
                next: plan.zmp_destination(k),
                t_ss: plan.steps[k].t_ss,
                t_ds: plan.steps[k].t_ds,
            };
            let d = step.duration();
            tl.push(start, step);
            start += d;
        }
        tl.hold = if last == 0 {
            plan.footholds[0].pos
        } else {
            plan.zmp_destination(last - 1)
        };
        tl
    }

    fn push(&mut self, start: f64, piece: Piece) {
        if self.count < MAX_PIECES {
            self.pieces[self.count] = (start, piece);
            self.count += 1;
        }
    }

    /// A sampler for increasing times.
    pub fn sampler(&self) -> Sampler<'_> {
        Sampler {
            timeline: self,
            cursor: 0,
        }
    }

    /// The reference `tau` s from now (any order; O(pieces)).
    pub fn at(&self, tau: f64) -> Vec2 {
        self.sampler().sample(tau)
    }
}

/// Samples a [`ZmpTimeline`] at non-decreasing times in amortised O(1).
#[derive(Debug)]
pub struct Sampler<'a> {
    timeline: &'a ZmpTimeline,
    cursor: usize,
}

impl Sampler<'_> {
    /// The reference `tau` s from now, m; `tau` must not decrease between calls.
    pub fn sample(&mut self, tau: f64) -> Vec2 {
        let tl = self.timeline;
        while self.cursor < tl.count {
            let (start, piece) = tl.pieces[self.cursor];
            if tau < start + piece.duration() {
                return piece.at(tau - start);
            }
            self.cursor += 1;
        }
        tl.hold
    }
}
