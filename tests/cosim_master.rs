//! The co-simulation master (`ipm cosim`): a system of packaged FMUs gives the same numbers as
//! the core library stepped directly, and a wrong connection file is rejected before the first
//! step with the offending line.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ipm::models::ModelKind;
use ipm::unit::{model_variables, Causality, ModelUnit, Start};
use ipm_fmu::cosim::{run_system, SystemSpec};

fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
            return PathBuf::from(dir);
        }
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cosim_fmus");
        ipm_fmu::package::build_and_package(&dir).expect("build and package the FMUs");
        dir
    })
}

fn system(text: &str) -> (tempfile::TempDir, SystemSpec) {
    let dir = tempfile::tempdir().unwrap();
    let text = text.replace("FMUS", &fmu_dir().display().to_string());
    let spec = SystemSpec::parse(&text, dir.path(), "system.txt").expect("valid system");
    (dir, spec)
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn single_fmu_system_matches_the_core_library_bit_for_bit() {
    let (dir, spec) = system(
        "fmu plant FMUS/LIPPFM.fmu\nset plant.strategy = ankle+hip\nset plant.init.xd0 = 0.25\nstep 0.01\nstop 3\n",
    );
    let csv = dir.path().join("out.csv");
    let res = run_system(&spec, &csv, &dir.path().join("work")).unwrap();
    assert_eq!(res.steps, 300);
    assert_eq!(res.stopped_by, None);
    let (header, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 301);

    let mut unit = ModelUnit::new(ModelKind::Lippfm);
    unit.set_string(0, "ankle+hip", false).unwrap();
    unit.xd0 = 0.25;
    unit.initialize(0.0).unwrap();
    let vars = model_variables(ModelKind::Lippfm);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0], 0.01 * k as f64);
        for (col, name) in header.iter().enumerate().skip(1) {
            let var = vars
                .iter()
                .find(|v| format!("plant.{}", v.name) == *name)
                .unwrap();
            assert_eq!(var.causality, Causality::Output);
            let expected = match var.start {
                Start::Real(_) => unit.get_real(var.vr).unwrap(),
                Start::Boolean(_) => f64::from(u8::from(unit.get_boolean(var.vr).unwrap())),
                Start::String(_) | Start::Integer(_) => continue,
            };
            assert_eq!(
                row[col].to_bits(),
                expected.to_bits(),
                "t={} {name}",
                row[0]
            );
        }
        if let Some(sim) = unit.sim_mut() {
            sim.advance(0.01);
        }
    }
}

#[test]
fn connected_plants_exchange_values_at_each_communication_point() {
    // A controlled LIPM drives the CoP of an external-strategy LIPM started at rest: the external
    // one sees the controlled one's CoP of the same communication point.
    let (dir, spec) = system(
        "fmu ctrl FMUS/LIPM.fmu\nfmu plant FMUS/LIPM.fmu\nset ctrl.init.xd0 = 0.1\nset plant.strategy = external\nset plant.init.xd0 = 0.1\nconnect ctrl.applied.cop -> plant.input.cop\nrecord ctrl.applied.cop\nrecord plant.applied.cop\nrecord plant.com.x\nstep 0.005\nstop 1\n",
    );
    let csv = dir.path().join("out.csv");
    run_system(&spec, &csv, &dir.path().join("work")).unwrap();
    let (header, rows) = read_csv(&csv);
    assert_eq!(
        header,
        [
            "time",
            "ctrl.applied.cop",
            "plant.applied.cop",
            "plant.com.x"
        ]
    );
    for row in &rows {
        assert_eq!(row[1], row[2], "t={}", row[0]);
    }
    assert!(rows.last().unwrap()[3].abs() < 0.05);
}

#[test]
fn wrong_systems_are_rejected_before_the_first_step_with_their_line() {
    let cases = [
        ("fmu a FMUS/LIPM.fmu\nconnect b.com.x -> a.input.cop\nstep 0.01\nstop 1\n", 2, "unknown instance `b`"),
        ("fmu a FMUS/LIPM.fmu\nconnect a.com.nope -> a.input.cop\nstep 0.01\nstop 1\n", 2, "no variable `com.nope`"),
        ("fmu a FMUS/LIPM.fmu\nfmu b FMUS/LIPM.fmu\nconnect a.input.cop -> b.input.cop\nstep 0.01\nstop 1\n", 3, "not an output"),
        ("fmu a FMUS/LIPM.fmu\nfmu b FMUS/LIPM.fmu\nconnect a.com.x -> b.com.x\nstep 0.01\nstop 1\n", 3, "not an input"),
        (
            "fmu a FMUS/LIPM.fmu\nfmu b FMUS/LIPM.fmu\nconnect a.com.x -> b.input.cop\nconnect a.cp -> b.input.cop\nstep 0.01\nstop 1\n",
            4,
            "connected twice",
        ),
        ("fmu a FMUS/LIPM.fmu\nfmu b FMUS/LIPM.fmu\nconnect a.fallen -> b.input.cop\nstep 0.01\nstop 1\n", 3, "Boolean"),
        ("fmu a FMUS/LIPM.fmu\nset a.com.x = 1\nstep 0.01\nstop 1\n", 2, "cannot be set"),
        ("fmu a FMUS/LIPM.fmu\nset a.robot.zc = tall\nstep 0.01\nstop 1\n", 2, "needs a number"),
        ("fmu a FMUS/LIPM.fmu\nstep 0.01\nrecord a.nope\nstop 1\n", 3, "no variable `nope`"),
    ];
    for (text, line, needle) in cases {
        let (dir, spec) = system(text);
        let csv = dir.path().join("out.csv");
        let err = run_system(&spec, &csv, &dir.path().join("work"))
            .expect_err(text)
            .to_string();
        assert!(
            err.contains(&format!("system.txt:{line}: ")) && err.contains(needle),
            "{text}: {err}"
        );
        assert!(!csv.exists());
    }
}

#[test]
fn a_bad_fmu_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bogus = dir.path().join("bogus.fmu");
    fs::write(&bogus, b"not a zip").unwrap();
    let spec = SystemSpec::parse("fmu a bogus.fmu\nstep 0.1\nstop 1\n", dir.path(), "s").unwrap();
    let err = run_system(&spec, &dir.path().join("o.csv"), &dir.path().join("w"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bogus.fmu") && err.contains("not a valid .fmu"),
        "{err}"
    );
}
