//! Prints one run as CSV: `cargo run --release --example trace_run -- MODEL STRATEGIES X0 XDOT0 [NAME=VALUE ...]`.
//! For example `cargo run --release --example trace_run -- lippfm ankle+hip 0 0.25 > run.csv`.

use std::process::ExitCode;

use ipm::models::ModelKind;
use ipm::params::Params;
use ipm::run::{run_case, Observer, Sample};
use ipm::strategy::StrategySet;

struct Csv;

impl Observer for Csv {
    fn on_sample(&mut self, s: &Sample) {
        let (o, u) = (s.outputs, s.input);
        println!(
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            s.time,
            o.x,
            o.xd,
            o.z,
            o.cp,
            o.cmp,
            u.cop,
            u.tau_w,
            u.zdd,
            o.theta_w,
            s.at_rest,
            s.fallen
        );
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        return Err("usage: trace_run MODEL STRATEGIES X0 XDOT0 [NAME=VALUE ...]".into());
    }
    let kind: ModelKind = args[0].parse()?;
    let set: StrategySet = args[1].parse()?;
    let (x0, xd0): (f64, f64) = (args[2].parse()?, args[3].parse()?);
    let mut p = Params::default();
    for o in &args[4..] {
        p.apply_override(o)?;
    }
    println!("t_s,x_m,xdot_mps,z_m,cp_m,cmp_m,cop_m,tau_nm,zdd_mps2,theta_w_rad,at_rest,fallen");
    let r = run_case(kind, &p, set, x0, xd0, &mut Csv)?;
    eprintln!("{:?}", r.outcome);
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
