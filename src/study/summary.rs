//! `summary.md` and the per-model decision maps (which strategies a state needs).

use std::fmt::Write as _;

use super::runner::StudyResults;
use crate::model::BalanceModel;
use crate::models::{Model, ModelKind};
use crate::params::PARAMS;
use crate::strategy::StrategySet;

/// The least a grid point needs, in the order a robot would escalate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Decision {
    /// Ankle alone recovers.
    Ankle,
    /// Needs the hip (flywheel) as well.
    Hip,
    /// Needs the height strategy as well.
    Height,
    /// Needs hip and height together.
    HipHeight,
    /// No non-stepping strategy recovers: a step is needed.
    Step,
}

impl Decision {
    /// Legend text.
    pub fn label(self) -> &'static str {
        match self {
            Decision::Ankle => "ankle",
            Decision::Hip => "ankle + hip",
            Decision::Height => "ankle + height",
            Decision::HipHeight => "ankle + hip + height",
            Decision::Step => "step needed",
        }
    }
}

const ESCALATION: [(Decision, StrategySet); 4] = [
    (
        Decision::Ankle,
        StrategySet {
            ankle: true,
            hip: false,
            height: false,
        },
    ),
    (
        Decision::Hip,
        StrategySet {
            ankle: true,
            hip: true,
            height: false,
        },
    ),
    (
        Decision::Height,
        StrategySet {
            ankle: true,
            hip: false,
            height: true,
        },
    ),
    (
        Decision::HipHeight,
        StrategySet {
            ankle: true,
            hip: true,
            height: true,
        },
    ),
];

/// `(x0, xdot0, decision)` per grid point of `model`, or `None` if the ankle set was not run.
pub fn decision_map(res: &StudyResults, model: ModelKind) -> Option<Vec<(f64, f64, Decision)>> {
    let rows = |set: StrategySet| {
        res.cases
            .iter()
            .filter(move |r| r.case.model == model && r.case.set == set)
    };
    let ankle: Vec<_> = rows(StrategySet::ANKLE).collect();
    if ankle.is_empty() {
        return None;
    }
    let ran: Vec<(Decision, Vec<bool>)> = ESCALATION
        .iter()
        .filter_map(|&(d, set)| {
            let r: Vec<bool> = rows(set).map(|r| r.result.recovered()).collect();
            (r.len() == ankle.len()).then_some((d, r))
        })
        .collect();
    Some(
        ankle
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let d = ran
                    .iter()
                    .find(|(_, ok)| ok[i])
                    .map_or(Decision::Step, |(d, _)| *d);
                (r.case.x0, r.case.xd0, d)
            })
            .collect(),
    )
}

/// Ranks the models by what their best strategy set achieves and checks the paper's conclusion
/// ("the Enhanced LIPPFM is the ablest") against it.
fn paper_comparison(s: &mut String, res: &StudyResults, models: &[ModelKind]) {
    let best = |m: ModelKind| {
        let combos = res.combos.iter().filter(move |c| c.model == m);
        let count = combos.clone().map(|c| c.recovered).max().unwrap_or(0);
        let v = combos
            .filter_map(|c| c.bisection.estimate())
            .fold(0.0, f64::max);
        (count, v)
    };
    if models.len() < 2 {
        return;
    }
    let mut by_v: Vec<(ModelKind, usize, f64)> =
        models.iter().map(|&m| (m, best(m).0, best(m).1)).collect();
    by_v.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
    let _ = writeln!(s, "\n## Against the paper's conclusion\n");
    let _ = writeln!(s, "Models ranked by the largest recoverable velocity at x0 = 0 with every strategy they have:\n");
    for (i, (m, count, v)) in by_v.iter().enumerate() {
        let _ = writeln!(
            s,
            "{}. {m}: {v:.4} m/s, {count} recovered grid points",
            i + 1
        );
    }
    let top_count = by_v.iter().map(|b| b.1).max().unwrap_or(0);
    let elippfm = by_v.iter().position(|b| b.0 == ModelKind::Elippfm);
    let verdict = match elippfm {
        None => "The Enhanced LIPPFM was not run.".to_string(),
        Some(0) if by_v[0].1 == top_count => "The Enhanced LIPPFM ranks first by both measures, as the paper concludes.".to_string(),
        Some(i) => format!(
            "The paper's conclusion that the Enhanced LIPPFM is the ablest model does not hold with these parameters: \
             it ranks {} of {} by velocity{}. With the same CoP range every ankle band holds the same grid points; \
             velocities differ through omega (a lower effective COM height gives a larger omega and a larger \
             velocity at x0 = 0), and the flywheel adds only `(tau_max/(m g)) (1 - exp(-omega T1))^2` to the band.",
            i + 1,
            by_v.len(),
            if by_v[i].1 == top_count { ", though it ties for the most recovered grid points" } else { "" }
        ),
    };
    let _ = writeln!(s, "\n{verdict}");
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.4}"))
}

/// The summary document.
pub fn summary_md(res: &StudyResults, figures: &[String]) -> String {
    let p = &res.params;
    let mut s = String::new();
    let _ = writeln!(s, "# Push-recovery study\n");
    let _ = writeln!(
        s,
        "Single support, no stepping; each run starts at (x0, xdot0) and must reach static balance \
         within {} s (see `ipm::run` for the exact criterion). Grid: x0 in [{}, {}] step {} m, \
         xdot0 in [{}, {}] step {} m/s ({} points per model and strategy set). CoP range \
         [{}, {}] m. Largest recoverable velocity at x0 = 0 by bisection to a bracket of 1e-4 m/s.\n",
        p.horizon, res.grid.x0.min, res.grid.x0.max, res.grid.x0.step, res.grid.xd0.min, res.grid.xd0.max,
        res.grid.xd0.step, res.grid.len(), p.cop_min(), p.cop_max()
    );
    let _ = writeln!(s, "## Results\n");
    let _ = writeln!(
        s,
        "| model | strategies | omega = -band slope (1/s) | recovered | v_max sim (m/s) | v_max theory (m/s) | sim - theory (m/s) | theory | grid points off theory |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---|---:|");
    for c in &res.combos {
        let est = c.bisection.estimate().or(c.bisection.recovered);
        let diff = est.map(|e| e - c.bisection.theory);
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {}/{} | {} | {:.4} | {} | {} | {} |",
            c.model,
            c.set,
            c.band.omega,
            c.recovered,
            c.total,
            opt(est),
            c.bisection.theory,
            diff.map_or_else(|| "-".into(), |d| format!("{d:+.4}")),
            if c.band.exact { "exact" } else { "approx." },
            if c.band.exact {
                c.theory_mismatches.to_string()
            } else {
                "-".into()
            },
        );
    }
    let mut models: Vec<ModelKind> = res.combos.iter().map(|c| c.model).collect();
    models.dedup();
    let _ = writeln!(
        s,
        "\n## Decision maps (grid points by the least strategy set that recovers)\n"
    );
    let _ = writeln!(
        s,
        "| model | ankle | + hip | + height | + hip + height | step needed |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|");
    for &m in &models {
        if let Some(cells) = decision_map(res, m) {
            let count = |d: Decision| cells.iter().filter(|c| c.2 == d).count();
            let _ = writeln!(
                s,
                "| {m} | {} | {} | {} | {} | {} |",
                count(Decision::Ankle),
                count(Decision::Hip),
                count(Decision::Height),
                count(Decision::HipHeight),
                count(Decision::Step)
            );
        }
    }
    paper_comparison(&mut s, res, &models);
    let _ = writeln!(s, "\n## Model constants\n");
    let _ = writeln!(
        s,
        "| model | omega free (1/s) | omega hip locked (1/s) | mass (kg) |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|");
    for &m in &models {
        if let Ok(model) = Model::new(m, p) {
            let l = model.lipm();
            let _ = writeln!(
                s,
                "| {m} | {:.4} | {:.4} | {:.3} |",
                l.omega, l.omega_locked, l.mass
            );
        }
    }
    let _ = writeln!(s, "\n## Parameters used\n");
    let _ = writeln!(s, "| parameter | value | unit | meaning |");
    let _ = writeln!(s, "|---|---:|---|---|");
    for spec in PARAMS {
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {} |",
            spec.name,
            spec.get(p),
            spec.si_unit,
            spec.description
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for f in figures {
        let _ = writeln!(s, "- `{f}.png` / `{f}.svg`");
    }
    s
}
