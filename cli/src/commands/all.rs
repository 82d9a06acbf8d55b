//! `ipm all`, the main job: every FMU, the study with its edge runs recorded, and the walking
//! co-simulation example, each stage one library call.

use std::path::{Path, PathBuf};

use clap::Args;

use ipm::telemetry::walking_run::WalkingPush;
use ipm_fmu::cosim::SystemSpec;

use super::cosim::run_and_record;
use super::study::{after_study, run_study, StudyArgs, StudyTelemetryArgs};
use crate::outputs::OutputArgs;
use crate::CliResult;

/// The shipped walking co-simulation: WalkingEngine.fmu on two LIPPFM.fmu plants.
const WALKING_SYSTEM: &str = include_str!("../../../examples/cosim/walking_lippfm.txt");

/// `ipm all` arguments.
#[derive(Args)]
pub struct AllArgs {
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    #[command(flatten)]
    study: StudyArgs,
}

/// Runs the main job into `OUT/{fmu,study,cosim,walking}`.
pub fn run(args: &AllArgs) -> CliResult {
    // The study's arguments are checked before anything is written.
    args.study.config()?;
    let out = &args.out;
    super::fmu::package_into(&out.join("fmu"))?;
    let res = run_study(&out.join("study"), &args.study)?;
    let edges = StudyTelemetryArgs {
        out: OutputArgs::fresh_files(&out.join("study"), "edges")?,
        run: Some("study".into()),
        ..Default::default()
    };
    after_study(&edges, &res)?;
    run_walking_example(out)?;
    record_walking_push(&out.join("walking"))
}

/// The walking engine recovering from a push, recorded directly into
/// OUT/walking/push_recovery.{mcap,rrd} (the robot in 3D: what `ipm view` shows first), and its
/// robot as OUT/walking/robot.urdf.
fn record_walking_push(dir: &Path) -> CliResult {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    // The robot itself, for Foxglove's 3D panel, RViz or a simulator (the URDF's joints are the
    // recording's `joint.*` signals).
    let urdf = dir.join("robot.urdf");
    let robot = ipm::engine::urdf::robot_urdf(
        &ipm::params::Params::default(),
        &ipm::engine::config::EngineConfig::default(),
    );
    std::fs::write(&urdf, robot).map_err(|e| format!("cannot write {}: {e}", urdf.display()))?;
    println!("walking: robot description in {}", urdf.display());
    let recordings = OutputArgs::fresh_files(dir, "push_recovery")?;
    let mut sinks = recordings.sinks("walking")?;
    let push = WalkingPush::default();
    let recorded =
        ipm::telemetry::walking_run::record_walking_push(&mut sinks, "walking", "engine", &push);
    let files = sinks.finish_all();
    let samples = recorded?;
    for f in files? {
        println!(
            "walking: recorded {samples} steps of a {} N s push recovery into {}",
            push.force.0.hypot(push.force.1) * push.duration,
            f.display()
        );
    }
    Ok(())
}

/// The walking example on the FMUs just packaged into OUT/fmu, results into OUT/cosim.
fn run_walking_example(out: &Path) -> CliResult {
    let dir = out.join("cosim");
    let mut spec = SystemSpec::parse(WALKING_SYSTEM, &dir, "examples/cosim/walking_lippfm.txt")?;
    for (_, path) in &mut spec.fmus {
        if let Some(name) = path.file_name() {
            *path = out.join("fmu").join(name);
        }
    }
    let csv = dir.join("walking_lippfm.csv");
    let recordings = OutputArgs::fresh_files(&dir, "walking_lippfm")?;
    run_and_record(&spec, &csv, &recordings, "walking", None)
}
