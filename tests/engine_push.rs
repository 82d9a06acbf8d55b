//! Push recovery while walking: the largest survivable impulse per strategy set, by bisection.
//!
//! Scenario: LIPPFM plant (flywheel torque limit 5 N m, angle limit 0.6 rad), walking forward
//! with L_sx = 0.04 m, T_ss = 0.3 s, T_ds = 0.1 s; a constant force acts for 0.1 s from the
//! start of the fifth single support (t = 2.1 s); survival = not fallen within 7 s. Impulses are
//! bisected to 1 mN s in [0, 20] N s. Checked: every set walks without a push, the sets are
//! ordered (ankle <= ankle+hip < ankle+hip+step), and a push between the ankle+hip and the
//! stepping limits is survived by stepping only.

use ipm::engine::*;
use ipm::params::Params;

const PUSH_START: f64 = 2.1;
const PUSH_TIME: f64 = 0.1;

fn survives(set: RecoverySet, impulse: f64, axis: usize) -> bool {
    let cfg = EngineConfig {
        recovery: set,
        ..EngineConfig::default()
    };
    let Ok(mut e) = WalkingEngine::new(cfg, Params::default(), 0.0) else {
        return false;
    };
    e.command(Command::Walk(Step {
        l_sx: 0.04,
        l_sy: 0.0,
        t_ss: 0.3,
        t_ds: 0.1,
    }));
    e.command(Command::Start);
    let mut stepped = false;
    for _ in 0..7000 {
        let t = e.time();
        let f = if (PUSH_START..PUSH_START + PUSH_TIME - 1e-9).contains(&t) {
            impulse / PUSH_TIME
        } else {
            0.0
        };
        let force = if axis == 0 { (f, 0.0) } else { (0.0, f) };
        e.set_push(force.0, force.1).unwrap();
        e.step();
        stepped |= e.outputs().strategy() == Strategy::Step;
        if e.outputs().fallen {
            return false;
        }
    }
    assert!(
        set.step || !stepped,
        "a set without stepping never reports the step strategy"
    );
    true
}

fn largest_impulse(set: RecoverySet, axis: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 20.0);
    assert!(
        survives(set, lo, axis),
        "{} fails without a push",
        set.name()
    );
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if survives(set, mid, axis) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn stepping_survives_pushes_that_ankle_and_hip_do_not() {
    let sets = [RecoverySet::ANKLE, RecoverySet::ANKLE_HIP, RecoverySet::ALL];
    let mut table = Vec::new();
    for axis in 0..2 {
        let row: Vec<f64> = sets.iter().map(|s| largest_impulse(*s, axis)).collect();
        table.push(row);
    }
    println!("largest survivable impulse, N s (push of 0.1 s at the start of single support, LIPPFM, walking 0.1 m/s)");
    println!(
        "{:<10} {:>8} {:>10} {:>15}",
        "direction", "ankle", "ankle+hip", "ankle+hip+step"
    );
    for (axis, row) in table.iter().enumerate() {
        let name = if axis == 0 { "forward" } else { "leftward" };
        println!(
            "{:<10} {:>8.3} {:>10.3} {:>15.3}",
            name, row[0], row[1], row[2]
        );
    }
    for row in &table {
        assert!(row[0] > 0.5, "the ankle survives a small push");
        assert!(row[1] >= row[0], "the hip adds to the ankle");
        assert!(
            row[2] > row[1] * 1.1,
            "stepping survives pushes the non-stepping sets do not: {row:?}"
        );
    }
    // A push stepping survives and ankle+hip does not, checked directly.
    let j = 0.5 * (table[0][1] + table[0][2]);
    assert!(survives(RecoverySet::ALL, j, 0) && !survives(RecoverySet::ANKLE_HIP, j, 0));
}
