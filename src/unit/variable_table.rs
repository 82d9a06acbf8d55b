//! A unit kind's expanded variable table with an index by value reference: built once per process
//! and kind, shared by every unit of that kind (FMU instances, their copies and saved states).

use std::fmt;
use std::ops::Deref;

use super::{VarType, Variable};

/// Value references above this are not indexed (none of our tables comes near it); a lookup of
/// one finds nothing, as for any reference the table does not hold.
const MAX_INDEXED_VR: usize = 4096;

/// The rows of one unit kind's variable table and, per scalar type, the row of every value
/// reference: a lookup is one bounds-checked array access, whatever the table's size (a master
/// reads every output each step, so this is on the hot path of `fmi2Get*`).
pub struct VariableTable<B> {
    rows: Vec<Variable<B>>,
    /// `by_vr[type][vr]` is the row's index plus one, 0 when no row has that type and reference.
    by_vr: [Vec<u16>; 4],
}

impl<B> VariableTable<B> {
    /// Indexes `rows`.
    ///
    /// # Panics
    /// If two rows share a type and value reference, a reference exceeds the indexed range or
    /// the table has more than 65534 rows: all are mistakes in a table declared in this crate,
    /// which its tests catch.
    pub fn new(rows: Vec<Variable<B>>) -> Self {
        let mut by_vr: [Vec<u16>; 4] = Default::default();
        assert!(
            rows.len() < usize::from(u16::MAX),
            "variable table too large"
        );
        for (i, v) in rows.iter().enumerate() {
            let vr = v.vr as usize;
            assert!(
                vr <= MAX_INDEXED_VR,
                "value reference {vr} of `{}` too large",
                v.name
            );
            let slots = &mut by_vr[type_index(v.var_type())];
            if slots.len() <= vr {
                slots.resize(vr + 1, 0);
            }
            assert!(
                slots[vr] == 0,
                "value reference {vr} of `{}` used twice",
                v.name
            );
            slots[vr] = i as u16 + 1;
        }
        Self { rows, by_vr }
    }

    /// A table without rows (what a unit holds while its own table is being built from it).
    pub const fn empty() -> Self {
        Self {
            rows: Vec::new(),
            by_vr: [Vec::new(), Vec::new(), Vec::new(), Vec::new()],
        }
    }

    /// The rows, in declaration order.
    pub fn rows(&self) -> &[Variable<B>] {
        &self.rows
    }

    /// The variable of type `t` with reference `vr`.
    #[inline]
    pub fn find(&self, t: VarType, vr: u32) -> Option<&Variable<B>> {
        let slot = *self.by_vr[type_index(t)].get(usize::try_from(vr).ok()?)?;
        self.rows.get(usize::from(slot).checked_sub(1)?)
    }
}

fn type_index(t: VarType) -> usize {
    match t {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

impl<B> Deref for VariableTable<B> {
    type Target = [Variable<B>];
    fn deref(&self) -> &[Variable<B>] {
        &self.rows
    }
}

/// Tables compare by their rows (the index follows from them); the same table is equal at once.
impl<B: PartialEq> PartialEq for VariableTable<B> {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other) || self.rows == other.rows
    }
}

/// The index is left out: it is the rows again.
impl<B: fmt::Debug> fmt::Debug for VariableTable<B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(&self.rows).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::ModelKind;
    use crate::unit::model_variables;

    #[test]
    fn the_index_finds_every_row_and_nothing_else() {
        for kind in ModelKind::ALL {
            let rows = model_variables(kind);
            let table = VariableTable::new(rows.clone());
            for v in &rows {
                assert_eq!(table.find(v.var_type(), v.vr), Some(v), "{}", v.name);
            }
            for t in [
                VarType::Real,
                VarType::Integer,
                VarType::Boolean,
                VarType::String,
            ] {
                for vr in (0..1000).chain([4096, 4097, u32::MAX]) {
                    let linear = rows.iter().find(|v| v.is(t, vr));
                    assert_eq!(table.find(t, vr), linear, "{t:?} {vr}");
                }
            }
        }
    }
}
