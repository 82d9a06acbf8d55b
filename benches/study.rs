//! `cargo bench --bench study`: one RK4 step per model, 100 controlled steps, and the whole default
//! study (3234 runs plus 14 bisections), on this machine's cores.

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};

use ipm::integrate::rk4;
use ipm::model::{BalanceModel, Input};
use ipm::models::{Model, ModelKind};
use ipm::params::Params;
use ipm::run::{Control, Simulator};
use ipm::strategy::StrategySet;
use ipm::study::{run_study, StudyConfig};

fn model_step(c: &mut Criterion) {
    let p = Params::default();
    for kind in ModelKind::ALL {
        let model = Model::new(kind, &p).expect("defaults are valid");
        let s = model.initial_state(0.01, 0.1);
        let u = Input {
            cop: 0.01,
            ..Input::default()
        };
        c.bench_function(&format!("rk4_step/{}", kind.name()), |b| {
            b.iter(|| rk4(&model, black_box(&s), &u, 1e-3))
        });
        let set = StrategySet::for_model(kind)
            .into_iter()
            .last()
            .unwrap_or(StrategySet::ANKLE);
        // 100 steps of 1 ms from a fresh push (0, 0.2 m/s) per iteration: per-step cost = time/100.
        // (Stepping one simulator forever would decay its state into subnormal numbers.)
        let sim = Simulator::new(kind, p, Control::Strategy(set), 0.0, 0.2, 0.0).expect("valid");
        c.bench_function(
            &format!("controlled_100_steps/{}/{set}", kind.name()),
            |b| {
                b.iter_batched(
                    || sim,
                    |mut s| {
                        s.advance(black_box(0.1));
                        s
                    },
                    BatchSize::SmallInput,
                )
            },
        );
    }
}

fn whole_study(c: &mut Criterion) {
    let cfg = StudyConfig::paper();
    let mut group = c.benchmark_group("study");
    group.sample_size(10);
    group.bench_function("paper_default", |b| {
        b.iter(|| run_study(black_box(&cfg)).expect("study runs"))
    });
    group.finish();
}

criterion_group!(benches, model_step, whole_study);
criterion_main!(benches);
