//! What an FMU state captures ([`RunState`]: the life-cycle state, the clocks, the unit's
//! configuration, inputs and simulator) and the handles given out for it.
//!
//! Identity and wiring (instance name, logger, categories, resource folder) are not part of it:
//! `fmi2SetFMUstate` restores the run, not who is running it. Handles are the addresses of boxed
//! snapshots that the instance owns; they are only ever compared, never dereferenced, so a
//! foreign or stale pointer is rejected instead of read.

use crate::any_unit::AnyUnit;
use crate::machine::Machine;

/// The dynamic state of an instance: everything `fmi2Reset` resets and an FMU state restores.
#[derive(Debug)]
pub struct RunState {
    /// Life-cycle state.
    pub machine: Machine,
    /// `startTime` of `fmi2SetupExperiment`, s.
    pub start_time: f64,
    /// `stopTime`, s, when defined.
    pub stop_time: Option<f64>,
    /// `tolerance`, when defined (the fixed-step RK4 does not use it).
    pub tolerance: Option<f64>,
    /// The master's time at the next communication point, s.
    pub time: f64,
    /// The model asked to end the run (a fall with `stop_on_fall`).
    pub terminated: bool,
    /// The configuration changed since the simulator was built (initialisation mode).
    pub dirty: bool,
    /// Configuration, inputs and (once initialised) the simulation.
    pub unit: AnyUnit,
}

impl RunState {
    /// The state right after `fmi2Instantiate`: start values everywhere.
    pub fn new(unit: AnyUnit) -> Self {
        Self {
            machine: Machine::Instantiated,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            time: 0.0,
            terminated: false,
            dirty: true,
            unit,
        }
    }
}

impl Clone for RunState {
    fn clone(&self) -> Self {
        Self {
            unit: self.unit.clone(),
            ..*self
        }
    }

    /// Reuses `self`'s buffers (FMU states are overwritten in place).
    fn clone_from(&mut self, source: &Self) {
        let Self {
            machine,
            start_time,
            stop_time,
            tolerance,
            time,
            terminated,
            dirty,
            unit,
        } = source;
        self.machine = *machine;
        self.start_time = *start_time;
        self.stop_time = *stop_time;
        self.tolerance = *tolerance;
        self.time = *time;
        self.terminated = *terminated;
        self.dirty = *dirty;
        self.unit.clone_from_unit(unit);
    }
}

/// One FMU state, owned by the instance that made it.
#[derive(Debug)]
pub struct SavedState {
    /// The captured run.
    pub run: RunState,
}

/// The FMU states an instance has handed out, freed with it at `fmi2FreeInstance`.
#[derive(Debug, Default)]
pub struct Snapshots {
    // Boxed on purpose: each snapshot's address is its handle and must not move as the Vec grows.
    #[allow(clippy::vec_box)]
    items: Vec<Box<SavedState>>,
}

impl Snapshots {
    /// The opaque handle of a snapshot: its address.
    fn handle_of(s: &SavedState) -> usize {
        s as *const SavedState as usize
    }

    /// Stores a new snapshot and returns its handle.
    pub fn add(&mut self, run: RunState) -> usize {
        let boxed = Box::new(SavedState { run });
        let handle = Self::handle_of(&boxed);
        self.items.push(boxed);
        handle
    }

    /// The snapshot behind `handle`, if this instance made it and has not freed it.
    pub fn get_mut(&mut self, handle: usize) -> Option<&mut SavedState> {
        self.items
            .iter_mut()
            .find(|s| Self::handle_of(s) == handle)
            .map(|b| &mut **b)
    }

    /// The snapshot behind `handle` (read only).
    pub fn get(&self, handle: usize) -> Option<&SavedState> {
        self.items
            .iter()
            .find(|s| Self::handle_of(s) == handle)
            .map(|b| &**b)
    }

    /// Frees the snapshot behind `handle`; false if there is none.
    pub fn remove(&mut self, handle: usize) -> bool {
        match self.items.iter().position(|s| Self::handle_of(s) == handle) {
            Some(i) => {
                self.items.swap_remove(i);
                true
            }
            None => false,
        }
    }

    /// How many snapshots are alive.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.items.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipm::models::ModelKind;
    use ipm::unit::{ModelUnit, UnitKind};

    fn model(kind: ModelKind) -> AnyUnit {
        AnyUnit::new(UnitKind::Model(kind))
    }

    #[test]
    fn handles_are_only_compared_and_die_with_remove() {
        let mut s = Snapshots::default();
        let a = s.add(RunState::new(model(ModelKind::Lipm)));
        let b = s.add(RunState::new(AnyUnit::new(UnitKind::WalkingEngine)));
        assert_ne!(a, b);
        assert!(s.get(a).is_some() && s.get_mut(b).is_some());
        assert!(s.get(a + 8).is_none());
        assert!(s.remove(a));
        assert!(!s.remove(a));
        assert!(s.get(a).is_none());
        assert_eq!(s.len(), 1);
    }

    #[test]
    fn clone_from_copies_the_run() {
        let mut unit = ModelUnit::new(ModelKind::Lippfm);
        unit.strategy = "ankle".into();
        unit.initialize(0.5).ok();
        let src = RunState {
            time: 0.5,
            machine: Machine::StepComplete,
            ..RunState::new(AnyUnit::Model(unit))
        };
        let mut dst = RunState::new(model(ModelKind::Lippfm));
        dst.clone_from(&src);
        assert_eq!(dst.unit, src.unit);
        assert_eq!(dst.time.to_bits(), src.time.to_bits());
        assert_eq!(dst.machine, Machine::StepComplete);
        // Across unit kinds the copy replaces the unit.
        let mut other = RunState::new(AnyUnit::new(UnitKind::WalkingEngine));
        other.clone_from(&src);
        assert_eq!(other.unit, src.unit);
    }
}
