//! Signals of a run-loop [`Sample`]: names and units from the unit's variable table, values
//! from the sample, and the events a sample sequence implies (push start/end, recovered,
//! fallen).

use crate::models::ModelKind;
use crate::run::Sample;
use crate::unit::{model_variables, Binding, ModelRow, Observed, SignalRead, MODEL_ROWS};

use super::format::{EventKind, Signal};

/// Reads one signal of a run-loop sample: the streamed row of [`MODEL_ROWS`] named so, read
/// by its own accessor (the one the FMU reads outputs with), or NaN for a name no row streams.
/// Built once per signal list, so a sample costs one accessor call per signal it streams.
#[derive(Debug, Clone, Copy)]
pub struct SignalReader {
    /// The row that streams the signal, if one does.
    row: Option<&'static ModelRow>,
    /// How its value is read, resolved from the row once (`None`: NaN).
    read: Option<SignalRead>,
}

/// Two readers are equal when they read the same row (the rows are `'static`: their address
/// says which).
impl PartialEq for SignalReader {
    fn eq(&self, other: &Self) -> bool {
        match (self.row, other.row) {
            (Some(a), Some(b)) => std::ptr::eq(a, b),
            (a, b) => a.is_none() && b.is_none(),
        }
    }
}

impl SignalReader {
    /// The reader of the signal `name` (see [`crate::unit::ModelRow::signal`]).
    pub fn named(name: &str) -> Self {
        let row = MODEL_ROWS.iter().find(|r| r.is_signal() && r.name == name);
        SignalReader {
            row,
            read: row.and_then(ModelRow::signal),
        }
    }

    /// Whether a row streams the signal (else every value read is NaN).
    pub fn streams(&self) -> bool {
        self.row.is_some()
    }

    /// The signal's value in the observation `o` of a sample.
    #[inline]
    pub fn read(&self, o: &Observed) -> f64 {
        self.read.map_or(f64::NAN, |r| r.read(o))
    }
}

/// The value of each signal of `readers` in the sample `s`, in their order.
pub fn sample_values<'a>(
    s: &Sample,
    readers: &'a [SignalReader],
) -> impl Iterator<Item = f64> + 'a {
    let o = Observed::of_sample(s);
    readers.iter().map(move |r| r.read(&o))
}

/// The signals a model's unit streams: every streamed row of its variable table (`com.x`, ...,
/// `applied.*`, `recovered`, `fallen`, the push force `input.push`); their values come from
/// [`sample_values`] by their [`SignalReader`]s. State variables are left out: the outputs already
/// carry the physics, and a sample has no raw state.
pub fn model_signals(kind: ModelKind) -> Vec<Signal> {
    model_variables(kind)
        .into_iter()
        .filter(|v| matches!(v.binding, Binding::Row(r) if MODEL_ROWS[r].is_signal()))
        .map(|v| Signal::new(v.name, v.si_unit))
        .collect()
}

/// Finds the events implied by successive samples.
#[derive(Debug, Clone, Default)]
pub struct EventDetector {
    /// The last sample's [`PUSHED`], [`AT_REST`] and [`FALLEN`] bits (none before the first).
    last: u8,
}

const PUSHED: u8 = 1;
const AT_REST: u8 = 2;
const FALLEN: u8 = 4;

impl EventDetector {
    /// Events at this sample: push start/end on the push force leaving/reaching zero, recovered
    /// when the criterion starts to hold, fallen when the run falls.
    #[inline]
    pub fn detect(&mut self, s: &Sample) -> SampleEvents {
        // Bits, not a list, and the edges only worked out when a flag changed: this runs on
        // the simulation thread at every sample.
        let now =
            u8::from(s.input.push != 0.0) | u8::from(s.at_rest) << 1 | u8::from(s.fallen) << 2;
        if now == self.last {
            return SampleEvents(0);
        }
        self.changed(now)
    }

    #[cold]
    fn changed(&mut self, now: u8) -> SampleEvents {
        let (rose, fell) = (now & !self.last, self.last & !now);
        self.last = now;
        SampleEvents(rose & PUSHED | (fell & PUSHED) << 1 | (rose & (AT_REST | FALLEN)) << 1)
    }
}

/// The events of one sample, in the order they are reported: push start, push end, recovered,
/// fallen (bit `i` of the set is `SampleEvents::ORDER[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleEvents(u8);

impl SampleEvents {
    const ORDER: [EventKind; 4] = [
        EventKind::PushStart,
        EventKind::PushEnd,
        EventKind::Recovered,
        EventKind::Fallen,
    ];

    /// Whether the sample implies no event.
    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl Iterator for SampleEvents {
    type Item = EventKind;

    fn next(&mut self) -> Option<EventKind> {
        if self.0 == 0 {
            return None;
        }
        let first = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(Self::ORDER[first])
    }
}

/// The events an engine reports through its outputs: a footstep when `steps.done` grows, a
/// strategy switch when `strategy` changes. The values at the start are the baseline, not
/// events; a count that drops (an FMU state rolled back) is followed without an event. The FMU's
/// stream and the walking run both detect them here.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputEvents {
    steps: Option<i32>,
    strategy: Option<String>,
}

impl OutputEvents {
    /// Starts from the outputs now (`None` for an output the unit does not have).
    pub fn new(steps: Option<i32>, strategy: Option<&str>) -> Self {
        Self {
            steps,
            strategy: strategy.map(str::to_string),
        }
    }

    /// The events since the last call, with their details (`3 steps done`, the strategy's
    /// name), footsteps first.
    pub fn detect(
        &mut self,
        steps: Option<i32>,
        strategy: Option<&str>,
    ) -> impl Iterator<Item = (EventKind, String)> {
        let step = match (steps, self.steps) {
            (Some(n), Some(last)) if n > last => {
                Some((EventKind::StepPlaced, format!("{n} steps done")))
            }
            _ => None,
        };
        if steps.is_some() {
            self.steps = steps;
        }
        let switch = match (strategy, self.strategy.as_deref()) {
            (Some(now), Some(last)) if now != last => {
                Some((EventKind::StrategySwitch, now.to_string()))
            }
            _ => None,
        };
        if let Some(now) = strategy {
            if self.strategy.as_deref() != Some(now) {
                self.strategy = Some(now.to_string());
            }
        }
        step.into_iter().chain(switch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_events_are_footsteps_and_strategy_switches_after_the_baseline() {
        let mut d = OutputEvents::new(Some(0), Some("none"));
        assert_eq!(d.detect(Some(0), Some("none")).count(), 0);
        let both: Vec<_> = d.detect(Some(1), Some("ankle")).collect();
        assert_eq!(
            both,
            [
                (EventKind::StepPlaced, "1 steps done".to_string()),
                (EventKind::StrategySwitch, "ankle".to_string())
            ]
        );
        // A rollback lowers the count without an event; the next step after it is one.
        assert_eq!(d.detect(Some(0), Some("ankle")).count(), 0);
        assert_eq!(d.detect(Some(1), Some("ankle")).count(), 1);
        // A unit without those outputs has no such events.
        let mut none = OutputEvents::new(None, None);
        assert_eq!(none.detect(None, None).count(), 0);
    }
    use crate::model::{Input, Outputs};

    #[test]
    fn every_signal_reads_its_own_field_of_a_sample() {
        let s = Sample {
            time: 0.5,
            outputs: Outputs {
                x: 1.0,
                xd: 2.0,
                z: 3.0,
                zd: 4.0,
                zmp: 5.0,
                cp: 6.0,
                cmp: 7.0,
                theta_w: 8.0,
                theta_w_dot: 9.0,
            },
            input: Input {
                cop: 10.0,
                tau_w: 11.0,
                zdd: 12.0,
                push: 15.0,
            },
            at_rest: true,
            fallen: false,
        };
        let expected = [
            ("com.x", 1.0),
            ("com.xd", 2.0),
            ("com.z", 3.0),
            ("com.zd", 4.0),
            ("zmp", 5.0),
            ("cp", 6.0),
            ("cmp", 7.0),
            ("flywheel.theta", 8.0),
            ("flywheel.theta_d", 9.0),
            ("applied.cop", 10.0),
            ("applied.tau_w", 11.0),
            ("applied.zdd", 12.0),
            ("recovered", 1.0),
            ("fallen", 0.0),
            ("input.push", 15.0),
        ];
        let names: Vec<String> = model_signals(ModelKind::Elippfm)
            .into_iter()
            .map(|sig| sig.name)
            .collect();
        let mut want: Vec<&str> = expected.iter().map(|(n, _)| *n).collect();
        let mut have: Vec<&str> = names.iter().map(String::as_str).collect();
        want.sort_unstable();
        have.sort_unstable();
        assert_eq!(have, want, "ELIPPFM streams every output and the push");
        let readers: Vec<SignalReader> = expected
            .iter()
            .map(|(name, _)| SignalReader::named(name))
            .chain([SignalReader::named("no.such")])
            .collect();
        let all: Vec<f64> = sample_values(&s, &readers).collect();
        for ((name, value), got) in expected.iter().zip(&all) {
            assert_eq!(*got, *value, "{name}");
        }
        assert!(all[expected.len()].is_nan());
    }

    #[test]
    fn lipm_signals_come_from_the_variable_table_with_units() {
        let sig = model_signals(ModelKind::Lipm);
        let names: Vec<&str> = sig.iter().map(|s| s.name.as_str()).collect();
        assert!(names.contains(&"com.x") && names.contains(&"input.push"));
        assert!(!names.contains(&"flywheel.theta"), "LIPM has no flywheel");
        let x = sig.iter().find(|s| s.name == "com.x").unwrap();
        assert_eq!(x.si_unit, "m");
    }

    #[test]
    fn push_and_recovery_edges_become_events() {
        let mut d = EventDetector::default();
        let mut s = Sample::EMPTY;
        assert_eq!(d.detect(&s).count(), 0);
        s.input.push = 10.0;
        assert_eq!(d.detect(&s).collect::<Vec<_>>(), vec![EventKind::PushStart]);
        s.input.push = 0.0;
        s.at_rest = true;
        assert_eq!(
            d.detect(&s).collect::<Vec<_>>(),
            vec![EventKind::PushEnd, EventKind::Recovered]
        );
        assert_eq!(d.detect(&s).count(), 0);
        // Several at once come in the order push start, push end, recovered, fallen.
        let mut first = EventDetector::default();
        s.input.push = f64::NAN;
        s.fallen = true;
        assert_eq!(
            first.detect(&s).collect::<Vec<_>>(),
            vec![
                EventKind::PushStart,
                EventKind::Recovered,
                EventKind::Fallen
            ]
        );
        s.input.push = 0.0;
        assert_eq!(
            first.detect(&s).collect::<Vec<_>>(),
            vec![EventKind::PushEnd]
        );
    }
}
