use ipm::model::ModelKind;
use ipm::params::Params;
use ipm::run::{run_case, NoObserver};
use ipm::strategy::StrategySet;
fn main() {
    let p = Params::default();
    for kind in ModelKind::ALL {
        for set in StrategySet::for_model(kind) {
            let mut n = 0;
            let t = std::time::Instant::now();
            for i in 0..21 { for j in 0..11 {
                let x0 = -0.2 + 0.02 * i as f64; let v = -0.5 + 0.1 * j as f64;
                if run_case(kind, &p, set, x0, v, &mut NoObserver).unwrap().recovered() { n += 1; }
            }}
            println!("{kind} {set}: {n} in {:?}", t.elapsed());
        }
    }
}
