//! The `ipm study` command: outputs, determinism and bad input.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

fn ipm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ipm"))
        .args(args)
        .output()
        .expect("ipm runs")
}

fn small_study(out: &Path, extra: &[&str]) -> Output {
    let out = out.to_str().expect("utf-8 temp path");
    let mut args = vec![
        "study",
        "--quiet",
        "--out",
        out,
        "--models",
        "lipm,lippfm",
        "--strategies",
        "ankle,ankle+hip",
    ];
    args.extend_from_slice(extra);
    ipm(&args)
}

fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = fs::read_dir(dir)
        .expect("out dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                fs::read(&p).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn study_writes_maps_tables_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_study(dir.path(), &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "runs.csv",
        "runs.json",
        "summary.md",
        "summary.png",
        "summary.svg",
        "map_lipm_ankle.png",
        "map_lipm_ankle.svg",
        "map_lippfm_ankle-hip.png",
        "decision_lippfm.png",
    ] {
        assert!(dir.path().join(f).is_file(), "missing {f}");
    }
    let csv = fs::read_to_string(dir.path().join("runs.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("model,strategies,x0_m,xdot0_mps,recovered,outcome,reason,time_s"));
    assert!(header.contains("robot.zc") && header.contains("limits.tau_max"));
    // lipm/ankle, lippfm/ankle, lippfm/ankle+hip: 3 x 231 rows.
    assert_eq!(csv.lines().count(), 1 + 3 * 231);
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("runs.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 3 * 231);
    assert_eq!(json["parameters"]["robot.zc"], 0.45);
    let md = fs::read_to_string(dir.path().join("summary.md")).unwrap();
    assert!(md.contains("| LIPM | ankle |") && md.contains("| LIPPFM | ankle+hip |"));
    let png = fs::read(dir.path().join("summary.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn same_arguments_give_the_same_bytes() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    assert!(small_study(a.path(), &["--param", "robot.zc=0.47"])
        .status
        .success());
    assert!(small_study(b.path(), &["--zc", "0.47"]).status.success());
    let (sa, sb) = (snapshot(a.path()), snapshot(b.path()));
    assert_eq!(sa.len(), sb.len());
    for ((na, ba), (nb, bb)) in sa.iter().zip(&sb) {
        assert_eq!(na, nb);
        if na.ends_with(".rrd") {
            // A Rerun recording carries chunk ids and a start time of its own (figures.rrd);
            // the figures it holds are the PNGs compared here.
            assert!(!ba.is_empty() && !bb.is_empty(), "{na} is empty");
            continue;
        }
        assert!(ba == bb, "{na} differs between identical runs");
    }
}

/// A second study with fewer models removes the first one's maps (they would read as current),
/// keeps files it did not write, and removes the staging folder a killed study left.
#[test]
fn a_new_study_replaces_the_old_ones_files_and_leaves_no_staging() {
    let dir = tempfile::tempdir().unwrap();
    assert!(small_study(dir.path(), &[]).status.success());
    let old_map = dir.path().join("map_lippfm_ankle.png");
    assert!(old_map.is_file());
    let mine = dir.path().join("notes.txt");
    fs::write(&mine, "a file of the user's").unwrap();
    // A staging folder of a process that no longer exists (PIDs are below 2^22 on Linux).
    let dead = dir.path().join(".staging-4194304999");
    fs::create_dir_all(&dead).unwrap();
    fs::write(dead.join("runs.csv"), "partial").unwrap();
    let out = ipm(&[
        "study",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
        "--models",
        "lipm",
        "--strategies",
        "ankle",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!old_map.exists(), "a map of the earlier study was left");
    assert!(dir.path().join("map_lipm_ankle.png").is_file());
    assert!(mine.is_file(), "a file the study did not write was removed");
    assert!(!dead.exists(), "the dead study's staging folder was left");
    let left: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with(".staging"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn finer_grids_and_parameter_overrides_apply() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_study(
        dir.path(),
        &[
            "--x0-min",
            "-0.05",
            "--x0-max",
            "0.05",
            "--x0-step",
            "0.01",
            "--xdot0-step",
            "0.05",
            "--foot-length",
            "0.12",
            "--tau-max",
            "4",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("runs.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 3 * 11 * 21);
    assert_eq!(json["parameters"]["robot.foot_length"], 0.12);
    assert_eq!(json["parameters"]["limits.tau_max"], 4.0);
}

#[test]
fn bad_input_names_the_problem_and_keeps_earlier_results() {
    let dir = tempfile::tempdir().unwrap();
    assert!(small_study(dir.path(), &[]).status.success());
    let before = snapshot(dir.path());
    let cases: &[(&[&str], &str)] = &[
        (&["--param", "robot.m_c=-1"], "robot.m_c"),
        (&["--param", "m_thigh=NaN"], "robot.m_thigh"),
        (&["--zc", "0"], "robot.zc"),
        (&["--foot-length", "0"], "robot.foot_length"),
        (&["--foot-length", "-0.1"], "robot.foot_length"),
        (&["--x0-step", "0"], "grid step for x0"),
        (&["--xdot0-step", "-1"], "grid step for xdot0"),
        (&["--models", "lipm,walker"], "unknown model `walker`"),
        (
            &["--strategies", "ankle+jump"],
            "unknown strategy `ankle+jump`",
        ),
        (
            &["--param", "robot.nope=1"],
            "unknown parameter `robot.nope`",
        ),
        (&["--param", "zc"], "cannot parse parameter override `zc`"),
        (&["--tolerance", "0"], "bisection tolerance"),
    ];
    for (extra, needle) in cases {
        let out = small_study(dir.path(), extra);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{extra:?} should fail");
        assert!(
            err.contains(needle),
            "{extra:?}: message `{err}` should name `{needle}`"
        );
        assert_eq!(
            snapshot(dir.path()),
            before,
            "{extra:?} touched earlier results"
        );
    }
}

#[test]
fn unwritable_out_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    fs::write(&file, b"x").unwrap();
    let out = small_study(&file.join("study"), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot write study output") && err.contains("a-file"),
        "{err}"
    );
    assert_eq!(fs::read(&file).unwrap(), b"x");
}

/// `--mcap FOLDER` names no file: refused before the study runs, nothing written beside the
/// folder (it used to write `FOLDER-1`).
#[test]
fn a_folder_given_as_a_recording_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("recordings");
    fs::create_dir(&folder).unwrap();
    let folder_arg = folder.to_str().expect("utf-8 temp path");
    let out = small_study(
        &dir.path().join("study"),
        &["--record-runs", "edges", "--mcap", folder_arg],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a folder, not a file name") && err.contains("recordings"),
        "{err}"
    );
    let names: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names.iter().any(|n| n.starts_with("recordings-")),
        "{names:?}"
    );
    assert_eq!(fs::read_dir(&folder).unwrap().count(), 0);
}

#[test]
fn params_lists_every_parameter() {
    let out = ipm(&["params"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for spec in ipm::params::PARAMS {
        assert!(text.contains(spec.name), "{}", spec.name);
    }
}

#[test]
fn unbounded_study_requests_are_refused_before_running() {
    let dir = tempfile::tempdir().unwrap();
    // Each axis is within its own limit; the whole study is not.
    let o = small_study(dir.path(), &["--x0-step", "1e-5", "--xdot0-step", "1e-4"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("runs") && err.contains("allowed"), "{err}");
    for bad in ["nan", "inf", "-1", "3601"] {
        let o = small_study(dir.path(), &["--wait-subscriber", bad]);
        assert!(!o.status.success(), "--wait-subscriber {bad} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("wait-subscriber") && !err.contains("panicked"),
            "{bad}: {err}"
        );
    }
}

#[test]
fn a_tolerance_below_the_float_spacing_still_ends() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ipm"))
        .args([
            "study",
            "--quiet",
            "--out",
            dir.path().to_str().unwrap(),
            "--models",
            "lipm",
            "--strategies",
            "ankle",
            "--x0-min",
            "0",
            "--x0-max",
            "0",
            "--xdot0-min",
            "0",
            "--xdot0-max",
            "0",
            "--tolerance",
            "1e-300",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("ipm runs");
    // Bounded: the old bisection never ended with such a tolerance.
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > std::time::Duration::from_secs(300) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the bisection did not end");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let o = child.wait_with_output().expect("ipm ends");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The bracket ends at adjacent floats around the capture-point velocity.
    let summary = fs::read_to_string(dir.path().join("summary.md")).unwrap();
    assert!(summary.contains("| LIPM | ankle |"), "{summary}");
}

#[test]
fn output_to_pipes_has_no_colour_and_a_closed_pipe_is_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = small_study(dir.path(), &[]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("study ran"), "{err}");
    assert!(!err.contains('\u{1b}'), "ANSI escapes in a pipe: {err:?}");
    // `ipm params | head -1`: the reader goes away after one line.
    let mut child = Command::new(env!("CARGO_BIN_EXE_ipm"))
        .arg("params")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("ipm runs");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("ipm ends");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "exit {:?}: {err}", o.status);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn fmu_into_a_file_says_it_cannot_write_the_fmus() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    fs::write(&file, b"x").unwrap();
    let o = ipm(&["fmu", "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot write the FMUs") && err.contains("a-file"),
        "{err}"
    );
    assert_eq!(fs::read(&file).unwrap(), b"x");
}

#[test]
fn huge_numbers_in_messages_read_as_people_write_them() {
    // Three hundred digits (or -inf) once stood where the value given was -1e300.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, shown) in [
        (
            vec!["--param", "robot.zc=-1e300"],
            "`robot.zc` = -1e300 is invalid",
        ),
        (vec!["--x0-min", "-1e300"], "would have 5e301 points"),
        (vec!["--x0-step", "1e-300"], "would have 4e299 points"),
    ] {
        let o = ipm(&[&["study", "--quiet", "--out", out][..], &args[..]].concat());
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(shown), "{args:?}: {err}");
        assert!(!err.contains("000000000000"), "{args:?}: {err}");
    }
}
