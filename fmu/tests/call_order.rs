//! Results depend on the values set, never on the order of calls (FMI 2.0 section 4.2.4,
//! checklist point 49). For every unit kind ([`UnitKind::ALL`], so a new model is covered by
//! itself), seeded random interleavings of fmi2Get* (any variables, any types) and fmi2Set*
//! (inputs and parameters, intermediate values first, the same final values) must give the
//! same outputs, bit for bit, as the plain order:
//! - in Initialization Mode, then exit and N doSteps (against: set all, exit, step);
//! - between steps, for inputs (against: set the final values, step);
//! - around fmi2Reset and fmi2GetFMUstate/fmi2SetFMUstate taken in Initialization Mode.
//!
//! The exported C functions are called in-process through the rlib, exactly as a host calls
//! the shared library. Cases come from a fixed seed: a failure names its kind and case.

use std::ffi::{CStr, CString};

use ipm::unit::{Causality, Start, UnitKind, VarType, Variable};
use ipm_fmu::exports::*;
use ipm_fmu::types::*;

/// SplitMix64: small, seeded, the same numbers on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

/// A value of any FMI type.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// Bit-exact comparison key (`-0.0` and NaN payloads included).
    fn bits(&self) -> String {
        match self {
            Value::Real(x) => format!("R{:016x}", x.to_bits()),
            Value::Integer(i) => format!("I{i}"),
            Value::Boolean(b) => format!("B{b}"),
            Value::String(s) => format!("S{s}"),
        }
    }
}

/// One row of a unit's table, whatever its binding type.
#[derive(Debug, Clone)]
struct Var {
    name: String,
    vr: u32,
    t: VarType,
    causality: Causality,
    start: Option<Value>,
    min: Option<f64>,
    max: Option<f64>,
}

fn rows<B>(vars: &[Variable<B>]) -> Vec<Var> {
    vars.iter()
        .map(|v| Var {
            name: v.name.clone(),
            vr: v.vr,
            t: v.var_type(),
            causality: v.causality,
            start: match &v.start {
                Start::Real(x) => x.map(Value::Real),
                Start::Integer(x) => x.map(Value::Integer),
                Start::Boolean(x) => x.map(Value::Boolean),
                Start::String(x) => x.map(|s| Value::String(s.into())),
            },
            min: v.min,
            max: v.max,
        })
        .collect()
}

fn table(kind: UnitKind) -> Vec<Var> {
    match kind {
        UnitKind::Model(k) => rows(&ipm::unit::model_variables(k)),
        UnitKind::WalkingEngine => rows(&ipm::engine::unit::engine_variables()),
    }
}

/// An instance driven through the exported functions, as a host drives the shared library.
struct Host {
    c: Fmi2Component,
}

impl Host {
    fn new(kind: UnitKind) -> Host {
        let guid = CString::new(ipm_fmu::package::guid(kind)).expect("guid");
        let callbacks = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        // SAFETY: NUL-terminated strings and a valid callback struct, as FMI requires.
        let c = unsafe {
            fmi2Instantiate(
                c"order".as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "{kind}: fmi2Instantiate");
        Host { c }
    }

    fn setup(&mut self) -> Fmi2Status {
        // SAFETY: a live instance of this host.
        unsafe { fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0) }
    }
    fn enter(&mut self) -> Fmi2Status {
        // SAFETY: a live instance of this host.
        unsafe { fmi2EnterInitializationMode(self.c) }
    }
    fn exit(&mut self) -> Fmi2Status {
        // SAFETY: a live instance of this host.
        unsafe { fmi2ExitInitializationMode(self.c) }
    }
    fn reset(&mut self) -> Fmi2Status {
        // SAFETY: a live instance of this host.
        unsafe { fmi2Reset(self.c) }
    }
    fn step(&mut self, t: f64, h: f64) -> Fmi2Status {
        // SAFETY: a live instance of this host.
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }
    fn get_state(&mut self) -> Fmi2FmuState {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        // SAFETY: a live instance; `s` is a valid out-pointer.
        assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut s) }, FMI2_OK);
        s
    }
    fn set_state(&mut self, s: Fmi2FmuState) -> Fmi2Status {
        // SAFETY: a live instance; `s` came from its fmi2GetFMUstate and is not freed.
        unsafe { fmi2SetFMUstate(self.c, s) }
    }
    fn free_state(&mut self, mut s: Fmi2FmuState) {
        // SAFETY: a live instance; `s` came from its fmi2GetFMUstate.
        assert_eq!(unsafe { fmi2FreeFMUstate(self.c, &mut s) }, FMI2_OK);
    }

    /// Reads `vars` (all of type `t`) in one call.
    fn get(&mut self, t: VarType, vars: &[&Var]) -> (Fmi2Status, Vec<Value>) {
        let vrs: Vec<u32> = vars.iter().map(|v| v.vr).collect();
        let n = vrs.len();
        // SAFETY (all four arms): a live instance; `vrs` and the output buffers hold `n`
        // elements. String pointers are copied before the next call, as FMI allows.
        unsafe {
            match t {
                VarType::Real => {
                    let mut out = vec![0.0; n];
                    let s = fmi2GetReal(self.c, vrs.as_ptr(), n, out.as_mut_ptr());
                    (s, out.into_iter().map(Value::Real).collect())
                }
                VarType::Integer => {
                    let mut out = vec![0; n];
                    let s = fmi2GetInteger(self.c, vrs.as_ptr(), n, out.as_mut_ptr());
                    (s, out.into_iter().map(Value::Integer).collect())
                }
                VarType::Boolean => {
                    let mut out = vec![0; n];
                    let s = fmi2GetBoolean(self.c, vrs.as_ptr(), n, out.as_mut_ptr());
                    (s, out.into_iter().map(|b| Value::Boolean(b != 0)).collect())
                }
                VarType::String => {
                    let mut out = vec![std::ptr::null(); n];
                    let s = fmi2GetString(self.c, vrs.as_ptr(), n, out.as_mut_ptr());
                    let texts = out
                        .into_iter()
                        .map(|p| {
                            Value::String(if p.is_null() {
                                String::new()
                            } else {
                                CStr::from_ptr(p).to_string_lossy().into_owned()
                            })
                        })
                        .collect();
                    (s, texts)
                }
            }
        }
    }

    fn set(&mut self, var: &Var, value: &Value) -> Fmi2Status {
        let vr = var.vr;
        // SAFETY (all arms): a live instance; one reference and one value of its type.
        unsafe {
            match value {
                Value::Real(x) => fmi2SetReal(self.c, &vr, 1, x),
                Value::Integer(i) => fmi2SetInteger(self.c, &vr, 1, i),
                Value::Boolean(b) => fmi2SetBoolean(self.c, &vr, 1, &Fmi2Boolean::from(*b)),
                Value::String(s) => {
                    let text = CString::new(s.as_str()).expect("no NUL in test strings");
                    let p = text.as_ptr();
                    fmi2SetString(self.c, &vr, 1, &p)
                }
            }
        }
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        // SAFETY: the instance of this host, freed exactly once.
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// Every output of every type, read type by type, each value with its name.
fn outputs(host: &mut Host, table: &[Var]) -> Vec<(String, String)> {
    let mut all = Vec::new();
    for t in [
        VarType::Real,
        VarType::Integer,
        VarType::Boolean,
        VarType::String,
    ] {
        let vars: Vec<&Var> = table
            .iter()
            .filter(|v| v.t == t && v.causality == Causality::Output)
            .collect();
        if vars.is_empty() {
            continue;
        }
        let (status, values) = host.get(t, &vars);
        assert_eq!(status, FMI2_OK, "reading every {t:?} output");
        for (v, x) in vars.iter().zip(values) {
            all.push((v.name.clone(), x.bits()));
        }
    }
    all
}

/// Whether setting `var` to `value` in Initialization Mode and initialising works on a fresh
/// instance (so random configurations stay valid).
fn accepted(kind: UnitKind, var: &Var, value: &Value) -> bool {
    let mut h = Host::new(kind);
    h.setup() == FMI2_OK
        && h.enter() == FMI2_OK
        && h.set(var, value) == FMI2_OK
        && h.exit() == FMI2_OK
}

/// Other values a variable may take, for the random cases; parameters keep only those that
/// initialise on their own. The String texts are known alternatives of the units' String
/// parameters (`strategy`, `engine.*`); unknown Strings keep their start value.
fn alternatives(kind: UnitKind, var: &Var, rng: &mut Rng) -> Vec<Value> {
    let Some(start) = var.start.clone() else {
        return Vec::new();
    };
    let candidates: Vec<Value> = match &start {
        Value::Real(x) => {
            let x = *x;
            let raw = if var.causality == Causality::Input {
                // Inputs: anything finite (commands are clamped, not refused); a wide spread
                // exercises clamps and edges.
                vec![x + 0.3 * (rng.unit() - 0.5), x + 2.0 * (rng.unit() - 0.5)]
            } else if x == 0.0 {
                vec![0.01, -0.01]
            } else {
                vec![x * 1.05, x * 0.95]
            };
            raw.into_iter()
                .filter(|v| var.min.is_none_or(|lo| *v >= lo) && var.max.is_none_or(|hi| *v <= hi))
                .map(Value::Real)
                .collect()
        }
        Value::Integer(i) => vec![Value::Integer(i.saturating_add(1))],
        Value::Boolean(b) => vec![Value::Boolean(!b)],
        Value::String(s) => {
            let known: &[&str] = match var.name.as_str() {
                "strategy" => &["ankle", "external", "ankle+hip"],
                "engine.model" => &["lipm", "elippfm"],
                "engine.recovery" => &["ankle", "none", "ankle+step"],
                "engine.plant" => &["external"],
                _ => &[],
            };
            known
                .iter()
                .filter(|k| **k != s.as_str())
                .map(|k| Value::String((*k).into()))
                .collect()
        }
    };
    if var.causality == Causality::Input {
        return candidates;
    }
    candidates
        .into_iter()
        .filter(|v| accepted(kind, var, v))
        .collect()
}

/// A variable the test writes, with the values it may take.
struct Writable {
    var: Var,
    /// Start value first, then the alternatives.
    values: Vec<Value>,
}

/// The variables the random cases write: every input, and a seeded sample of parameters
/// (`telemetry.*` is the instance's wiring and would open a network session: left out).
fn writables(kind: UnitKind, table: &[Var], rng: &mut Rng) -> Vec<Writable> {
    let mut out = Vec::new();
    for var in table {
        let sampled = match var.causality {
            Causality::Input => true,
            Causality::Parameter => !var.name.starts_with("telemetry.") && rng.chance(0.5),
            Causality::Output => false,
        };
        if !sampled {
            continue;
        }
        let Some(start) = var.start.clone() else {
            continue;
        };
        let mut values = vec![start];
        values.extend(alternatives(kind, var, rng));
        out.push(Writable {
            var: var.clone(),
            values,
        });
    }
    out
}

/// One random case: the final values, and the interleaving of calls in Initialization Mode.
struct Case {
    finals: Vec<(usize, Value)>,
    calls: Vec<Call>,
}

enum Call {
    Get(VarType, Vec<usize>),
    Set(usize, Value),
}

/// Draws final values for a few writables (each kept at its start value or changed), then an
/// interleaving: gets of random variables of random types, and sets of intermediate values
/// (inputs: any of theirs; parameters: start or final, so every configuration a get sees is a
/// mix of individually valid ones), each written variable ending on its final value.
fn draw(rng: &mut Rng, w: &[Writable], table: &[Var], inputs_only: bool) -> Case {
    let mut finals = Vec::new();
    for (i, wr) in w.iter().enumerate() {
        if inputs_only && wr.var.causality != Causality::Input {
            continue;
        }
        let p = if wr.var.causality == Causality::Input {
            0.5
        } else {
            0.15
        };
        if rng.chance(p) {
            let v = wr.values[rng.below(wr.values.len())].clone();
            finals.push((i, v));
        }
    }
    let mut calls = Vec::new();
    for (i, fin) in &finals {
        let wr = &w[*i];
        for _ in 0..rng.below(3) {
            let v = if wr.var.causality == Causality::Input {
                wr.values[rng.below(wr.values.len())].clone()
            } else if rng.chance(0.5) {
                wr.values[0].clone()
            } else {
                fin.clone()
            };
            calls.push(Call::Set(*i, v));
        }
    }
    let types = [
        VarType::Real,
        VarType::Integer,
        VarType::Boolean,
        VarType::String,
    ];
    for _ in 0..2 + rng.below(6) {
        let t = types[rng.below(types.len())];
        // Mostly outputs (the reads that compute something), sometimes anything of the type.
        let outputs_only = rng.chance(0.7);
        let of_type: Vec<usize> = (0..table.len())
            .filter(|k| table[*k].t == t)
            .filter(|k| !outputs_only || table[*k].causality == Causality::Output)
            .collect();
        if of_type.is_empty() {
            continue;
        }
        let picked: Vec<usize> = (0..1 + rng.below(6))
            .map(|_| of_type[rng.below(of_type.len())])
            .collect();
        calls.push(Call::Get(t, picked));
    }
    // Shuffle (Fisher-Yates), then append each variable's final write after its last one.
    for k in (1..calls.len()).rev() {
        calls.swap(k, rng.below(k + 1));
    }
    for (i, fin) in &finals {
        let last = calls
            .iter()
            .rposition(|c| matches!(c, Call::Set(j, _) if j == i))
            .map_or(rng.below(calls.len() + 1), |p| {
                p + 1 + rng.below(calls.len() - p)
            });
        calls.insert(last, Call::Set(*i, fin.clone()));
    }
    Case { finals, calls }
}

const STEPS: usize = 120;
const H: f64 = 0.01;

/// Steps and reads every output after each step; stops at the first non-OK step (the status
/// is part of the record).
fn run_steps(host: &mut Host, table: &[Var], from: usize, record: &mut Vec<String>) {
    for k in from..STEPS {
        let status = host.step(k as f64 * H, H);
        record.push(format!("step {k}: status {status}"));
        if status != FMI2_OK {
            return;
        }
        for (name, bits) in outputs(host, table) {
            record.push(format!("{k} {name} {bits}"));
        }
    }
}

fn after_exit(host: &mut Host, table: &[Var], record: &mut Vec<String>) {
    for (name, bits) in outputs(host, table) {
        record.push(format!("init {name} {bits}"));
    }
}

/// The plain order: set every final value, exit, step. `None` if the configuration is refused.
fn plain(kind: UnitKind, w: &[Writable], table: &[Var], case: &Case) -> Option<Vec<String>> {
    let mut h = Host::new(kind);
    assert_eq!(h.setup(), FMI2_OK);
    assert_eq!(h.enter(), FMI2_OK);
    for (i, v) in &case.finals {
        assert_eq!(h.set(&w[*i].var, v), FMI2_OK, "{}", w[*i].var.name);
    }
    if h.exit() != FMI2_OK {
        return None;
    }
    let mut record = Vec::new();
    after_exit(&mut h, table, &mut record);
    run_steps(&mut h, table, 0, &mut record);
    Some(record)
}

/// Plays the case's calls; every one must succeed.
fn play(h: &mut Host, w: &[Writable], table: &[Var], case: &Case, what: &str) {
    for call in &case.calls {
        match call {
            Call::Set(i, v) => {
                let s = h.set(&w[*i].var, v);
                assert_eq!(s, FMI2_OK, "{what}: set {} = {v:?}", w[*i].var.name);
            }
            Call::Get(t, picked) => {
                let vars: Vec<&Var> = picked.iter().map(|k| &table[*k]).collect();
                let (s, _) = h.get(*t, &vars);
                assert_eq!(s, FMI2_OK, "{what}: get {t:?}");
            }
        }
    }
}

/// Records a failure (the plain order's record `expected` against `got`), so one run reports
/// every failing kind and case.
fn check(
    failures: &mut Vec<String>,
    got: &[String],
    expected: &[String],
    what: impl FnOnce() -> String,
) {
    if got != expected {
        failures.push(format!("{}: {}", what(), first_difference(expected, got)));
    }
}

fn first_difference(a: &[String], b: &[String]) -> String {
    let differing = a.iter().zip(b).filter(|(x, y)| x != y).count();
    match a.iter().zip(b).find(|(x, y)| x != y) {
        Some((x, y)) => format!(
            "{differing} values differ; first: plain `{x}`, interleaved `{y}` (lengths {} and {})",
            a.len(),
            b.len()
        ),
        None => format!("lengths {} and {}", a.len(), b.len()),
    }
}

/// A kind's table, its writable variables, and its cases with the plain order's record.
type Drawn = (Vec<Var>, Vec<Writable>, Vec<(Case, Vec<String>)>);

/// Cases per unit kind for each test.
const CASES: usize = 10;

/// Seeded cases per kind: the writable variables and the cases whose configuration the plain
/// order accepts, with the plain order's record.
fn cases(kind: UnitKind, seed: u64, inputs_only: bool) -> Drawn {
    let table = table(kind);
    let mut rng = Rng(seed ^ (u64::from(kind.tag()) << 32));
    let w = writables(kind, &table, &mut rng);
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < CASES && tries < 4 * CASES {
        tries += 1;
        let case = draw(&mut rng, &w, &table, inputs_only);
        if let Some(record) = plain(kind, &w, &table, &case) {
            out.push((case, record));
        }
    }
    assert_eq!(out.len(), CASES, "{kind}: too many refused configurations");
    (table, w, out)
}

#[test]
fn interleaved_gets_and_sets_in_initialization_mode_give_the_plain_order_results() {
    let mut failures = Vec::new();
    for kind in UnitKind::ALL {
        let (table, w, cases) = cases(kind, 0x0001_e550_2026, false);
        for (n, (case, expected)) in cases.iter().enumerate() {
            let mut h = Host::new(kind);
            assert_eq!(h.setup(), FMI2_OK);
            assert_eq!(h.enter(), FMI2_OK);
            play(&mut h, &w, &table, case, &format!("{kind} case {n}"));
            assert_eq!(h.exit(), FMI2_OK, "{kind} case {n}: exit");
            let mut record = Vec::new();
            after_exit(&mut h, &table, &mut record);
            run_steps(&mut h, &table, 0, &mut record);
            check(&mut failures, &record, expected, || {
                format!("{kind} case {n}")
            });
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn reset_and_fmu_states_around_initialization_mode_give_the_plain_order_results() {
    let mut failures = Vec::new();
    for kind in UnitKind::ALL {
        let (table, w, cases) = cases(kind, 0x0005_747e_2026, false);
        for (n, (case, expected)) in cases.iter().enumerate() {
            let what = format!("{kind} case {n}");
            let mut h = Host::new(kind);
            assert_eq!(h.setup(), FMI2_OK);
            // A state taken before initialisation, restored after a whole interleaved run.
            let fresh = h.get_state();
            assert_eq!(h.enter(), FMI2_OK);
            play(&mut h, &w, &table, case, &what);
            // A state taken in Initialization Mode, after the early reads; restored after
            // stepping, it must exit exactly as if nothing had been read.
            let in_init = h.get_state();
            assert_eq!(h.exit(), FMI2_OK);
            // (A fall at once may end this step; the state is restored either way.)
            h.step(0.0, H);
            assert_eq!(h.set_state(in_init), FMI2_OK, "{what}: restore init state");
            assert_eq!(h.exit(), FMI2_OK, "{what}: exit after restore");
            let mut record = Vec::new();
            after_exit(&mut h, &table, &mut record);
            run_steps(&mut h, &table, 0, &mut record);
            check(&mut failures, &record, expected, || {
                format!("{what}, restored Initialization Mode state")
            });
            // fmi2Reset, then the interleaving again.
            assert_eq!(h.reset(), FMI2_OK);
            assert_eq!(h.setup(), FMI2_OK);
            assert_eq!(h.enter(), FMI2_OK);
            play(&mut h, &w, &table, case, &what);
            assert_eq!(h.exit(), FMI2_OK);
            let mut record = Vec::new();
            after_exit(&mut h, &table, &mut record);
            run_steps(&mut h, &table, 0, &mut record);
            check(&mut failures, &record, expected, || {
                format!("{what}, after fmi2Reset")
            });
            // The pre-initialisation state, then the plain order.
            assert_eq!(h.set_state(fresh), FMI2_OK);
            assert_eq!(h.enter(), FMI2_OK);
            for (i, v) in &case.finals {
                assert_eq!(h.set(&w[*i].var, v), FMI2_OK);
            }
            assert_eq!(h.exit(), FMI2_OK);
            let mut record = Vec::new();
            after_exit(&mut h, &table, &mut record);
            run_steps(&mut h, &table, 0, &mut record);
            check(&mut failures, &record, expected, || {
                format!("{what}, restored pre-initialisation state")
            });
            h.free_state(fresh);
            h.free_state(in_init);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Between steps, the inputs' intermediate values and the direct-feedthrough reads in between
/// (a master iterating an algebraic loop at one communication point) must not change the step:
/// each case runs `WARM` plain steps, then at one communication point the case's calls on
/// inputs only, then the rest, against the same with only the final values set there.
#[test]
fn interleaved_gets_and_sets_of_inputs_between_steps_give_the_plain_order_results() {
    const WARM: usize = 30;
    let mut failures = Vec::new();
    for kind in UnitKind::ALL {
        let (table, w, cases) = cases(kind, 0x000f_eed7_2026, true);
        for (n, (case, _)) in cases.iter().enumerate() {
            let what = format!("{kind} case {n}");
            let mut records = Vec::new();
            for interleaved in [false, true] {
                let mut h = Host::new(kind);
                assert_eq!(h.setup(), FMI2_OK);
                assert_eq!(h.enter(), FMI2_OK);
                assert_eq!(h.exit(), FMI2_OK);
                let mut record = Vec::new();
                for k in 0..WARM {
                    assert_eq!(h.step(k as f64 * H, H), FMI2_OK, "{what}: warm-up");
                }
                if interleaved {
                    play(&mut h, &w, &table, case, &what);
                    // Read every output twice more: a read must not move the unit.
                    outputs(&mut h, &table);
                } else {
                    for (i, v) in &case.finals {
                        assert_eq!(h.set(&w[*i].var, v), FMI2_OK, "{what}");
                    }
                }
                after_exit(&mut h, &table, &mut record);
                run_steps(&mut h, &table, WARM, &mut record);
                records.push(record);
            }
            check(&mut failures, &records[1], &records[0], || {
                format!("{what}, between steps")
            });
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
