//! `runs.csv` and `runs.json`: one row per run, each with the parameters it used.

use serde_json::{json, Value};

use super::runner::{CaseResult, StudyResults};
use crate::params::PARAMS;
use crate::run::Outcome;

/// Outcome name and reason of a run.
fn outcome_text(r: &CaseResult) -> (&'static str, &'static str) {
    match r.result.outcome {
        Outcome::Recovered { .. } => ("recovered", ""),
        Outcome::Fallen { reason, .. } => ("fallen", reason.as_str()),
        Outcome::Running => ("not recovered", "horizon reached"),
    }
}

/// The CSV text: fixed columns, then one column per parameter (table order).
pub fn runs_csv(res: &StudyResults) -> String {
    let mut out = String::from(
        "model,strategies,x0_m,xdot0_mps,recovered,outcome,reason,time_s,peak_cop_m,peak_torque_nm,peak_flywheel_angle_rad,peak_zdd_mps2",
    );
    for spec in PARAMS {
        out.push(',');
        out.push_str(spec.name);
    }
    out.push('\n');
    let params: Vec<String> = res
        .params
        .entries()
        .iter()
        .map(|(_, v)| v.to_string())
        .collect();
    let params = params.join(",");
    let horizon = res.params.horizon;
    for r in &res.cases {
        let (outcome, reason) = outcome_text(r);
        let m = r.result.monitor;
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.case.model.display_name(),
            r.case.set,
            r.case.x0,
            r.case.xd0,
            r.result.recovered(),
            outcome,
            reason,
            r.time(horizon),
            m.peak_cop,
            m.peak_torque,
            m.peak_theta,
            m.peak_zdd,
            params
        ));
    }
    out
}

/// The JSON document: parameters and grid once, then every run and every (model, set) summary.
pub fn runs_json(res: &StudyResults) -> Value {
    let params: serde_json::Map<String, Value> = res
        .params
        .entries()
        .into_iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    let horizon = res.params.horizon;
    let runs: Vec<Value> = res
        .cases
        .iter()
        .map(|r| {
            let (outcome, reason) = outcome_text(r);
            let m = r.result.monitor;
            json!({
                "model": r.case.model.display_name(),
                "strategies": r.case.set.to_string(),
                "x0_m": r.case.x0,
                "xdot0_mps": r.case.xd0,
                "recovered": r.result.recovered(),
                "outcome": outcome,
                "reason": reason,
                "time_s": r.time(horizon),
                "peak_cop_m": m.peak_cop,
                "peak_torque_nm": m.peak_torque,
                "peak_flywheel_angle_rad": m.peak_theta,
                "peak_zdd_mps2": m.peak_zdd,
            })
        })
        .collect();
    let combos: Vec<Value> = res
        .combos
        .iter()
        .map(|c| {
            json!({
                "model": c.model.display_name(),
                "strategies": c.set.to_string(),
                "recovered": c.recovered,
                "total": c.total,
                "max_velocity_at_x0_0_mps": c.bisection.estimate(),
                "bisection_bracket_mps": [c.bisection.recovered, c.bisection.fallen],
                "theory_max_velocity_mps": c.bisection.theory,
                "theory_exact": c.band.exact,
                "omega": c.band.omega,
                "band_capture_point_m": [c.band.lo, c.band.hi],
                "flywheel_widening_m": c.band.widening,
                "theory_mismatches": c.theory_mismatches,
            })
        })
        .collect();
    json!({
        "format": "ipm-study",
        "version": 1,
        "ipm_version": env!("CARGO_PKG_VERSION"),
        "parameters": params,
        "grid": res.grid,
        "summary": combos,
        "runs": runs,
    })
}
