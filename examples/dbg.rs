use ipm::model::ModelKind;
use ipm::params::Params;
use ipm::run::{run_case, NoObserver};
use ipm::strategy::StrategySet;
fn main() {
    let p = Params::default();
    for (k, s) in [(ModelKind::Elippfm, "ankle+hip"), (ModelKind::Lippfm, "ankle+hip")] {
        for (x0, v) in [(0.0, 0.1), (0.0, 0.2), (0.02, -0.1), (0.1, -0.5), (0.0,0.25), (0.0, 0.26)] {
            let r = run_case(k, &p, s.parse().unwrap(), x0, v, &mut NoObserver).unwrap();
            println!("{k} {s} {x0} {v}: {:?} {:?}", r.outcome, r.monitor);
        }
    }
}
