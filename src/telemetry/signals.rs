//! Signals of a run-loop [`Sample`]: names and units from the unit's variable table, values
//! from the sample, and the events a sample sequence implies (push start/end, recovered,
//! fallen).

use std::collections::HashMap;
use std::sync::OnceLock;

use crate::models::ModelKind;
use crate::run::Sample;
use crate::unit::{model_variables, Binding, InputField, OutputField};

use super::format::{EventKind, Signal};

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Every value a run-loop sample carries, in one array (straight-line code, no calls): the
/// publisher copies the ones its signals name by [`sample_slot`].
pub fn sample_values(s: &Sample) -> [f64; SAMPLE_SLOTS] {
    [
        s.outputs.x,
        s.outputs.xd,
        s.outputs.z,
        s.outputs.zd,
        s.outputs.zmp,
        s.outputs.cp,
        s.outputs.cmp,
        s.outputs.theta_w,
        s.outputs.theta_w_dot,
        s.input.cop,
        s.input.tau_w,
        s.input.zdd,
        flag(s.at_rest),
        flag(s.fallen),
        s.input.push,
        f64::NAN,
    ]
}

/// Length of [`sample_values`]; its last slot is NaN (for signals a sample does not carry).
pub const SAMPLE_SLOTS: usize = 16;

/// Slot in [`sample_values`] of what a table row is bound to, if a sample carries it.
fn binding_slot(binding: Binding) -> Option<usize> {
    match binding {
        Binding::Out(f) => Some(match f {
            OutputField::X => 0,
            OutputField::Xd => 1,
            OutputField::Z => 2,
            OutputField::Zd => 3,
            OutputField::Zmp => 4,
            OutputField::Cp => 5,
            OutputField::Cmp => 6,
            OutputField::ThetaW => 7,
            OutputField::ThetaWDot => 8,
            OutputField::AppliedCop => 9,
            OutputField::AppliedTau => 10,
            OutputField::AppliedZdd => 11,
            OutputField::Recovered => 12,
            OutputField::Fallen => 13,
        }),
        Binding::In(InputField::Push) => Some(14),
        _ => None,
    }
}

/// Slot in [`sample_values`] of a signal name of a model's variable table (the NaN slot for
/// any other name). The name-to-slot map is built once from every registered table (the first
/// table naming a variable decides), not per call: every recorded unit asks for each signal.
pub fn sample_slot(name: &str) -> usize {
    static SLOTS: OnceLock<HashMap<String, Option<usize>>> = OnceLock::new();
    let slots = SLOTS.get_or_init(|| {
        let mut map = HashMap::new();
        for v in ModelKind::ALL.into_iter().flat_map(model_variables) {
            map.entry(v.name).or_insert(binding_slot(v.binding));
        }
        map
    });
    slots
        .get(name)
        .copied()
        .flatten()
        .unwrap_or(SAMPLE_SLOTS - 1)
}

/// The signals a model's unit streams: every output of its variable table (`com.x`, ...,
/// `applied.*`, `recovered`, `fallen`) plus the push force `input.push`; their values come from
/// [`sample_values`] by [`sample_slot`]. State variables are left out: the outputs already
/// carry the physics, and a sample has no raw state.
pub fn model_signals(kind: ModelKind) -> Vec<Signal> {
    model_variables(kind)
        .into_iter()
        .filter(|v| matches!(v.binding, Binding::Out(_) | Binding::In(InputField::Push)))
        .map(|v| Signal::new(v.name, v.unit))
        .collect()
}

/// The unit of a signal name in any model's variable table (for streams that carry names
/// only, such as a co-simulation CSV); empty if no table has it.
pub fn unit_of(name: &str) -> &'static str {
    ModelKind::ALL
        .iter()
        .flat_map(|k| model_variables(*k))
        .find(|v| v.name == name)
        .map_or("", |v| v.unit)
}

/// Finds the events implied by successive samples.
#[derive(Debug, Clone, Default)]
pub struct EventDetector {
    last: Option<(bool, bool, bool)>,
}

impl EventDetector {
    /// Events at this sample: push start/end on the push force leaving/reaching zero, recovered
    /// when the criterion starts to hold, fallen when the run falls.
    pub fn detect(&mut self, s: &Sample) -> impl Iterator<Item = EventKind> {
        let now = (s.input.push != 0.0, s.at_rest, s.fallen);
        let (push, rest, fallen) = self.last.unwrap_or((false, false, false));
        self.last = Some(now);
        [
            (now.0 && !push, EventKind::PushStart),
            (!now.0 && push, EventKind::PushEnd),
            (now.1 && !rest, EventKind::Recovered),
            (now.2 && !fallen, EventKind::Fallen),
        ]
        .into_iter()
        .filter_map(|(hit, kind)| hit.then_some(kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let all = sample_values(&s);
        for (name, value) in expected {
            assert_eq!(all[sample_slot(name)], value, "{name}");
        }
        assert!(all[sample_slot("no.such")].is_nan());
    }

    #[test]
    fn lipm_signals_come_from_the_variable_table_with_units() {
        let sig = model_signals(ModelKind::Lipm);
        let names: Vec<&str> = sig.iter().map(|s| s.name.as_str()).collect();
        assert!(names.contains(&"com.x") && names.contains(&"input.push"));
        assert!(!names.contains(&"flywheel.theta"), "LIPM has no flywheel");
        let x = sig.iter().find(|s| s.name == "com.x").unwrap();
        assert_eq!(x.unit, "m");
        assert_eq!(unit_of("applied.tau_w"), "N.m");
    }

    #[test]
    fn push_and_recovery_edges_become_events() {
        let mut d = EventDetector::default();
        let mut s = Sample {
            time: 0.0,
            outputs: Outputs::default(),
            input: Input::default(),
            at_rest: false,
            fallen: false,
        };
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
    }
}
