//! `ipm cosim` against faults and hostile input (issue 10, section 2): runs that fail, are
//! interrupted or end off the step grid keep their rows and say why; absurd grids and outputs
//! that would overwrite an input are refused; FMU archives that lie (truncated library, symbolic
//! links, traversal, a modelIdentifier that is a path, zip bombs, FIFOs) are refused with the
//! reason, never a crash or a hang; and a seeded fuzz loop over the shipped connection file
//! ends every mutation in success or a clear error. The CLI cases run the `ipm` binary as a
//! subprocess with a timeout (a crash there is a failed assertion, not a dead test harness).

use std::ffi::OsString;
use std::fs;
use std::io::{Cursor, Read, Write};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use ipm::models::ModelKind;
use ipm::unit::{model_variables, ModelUnit};
use ipm_fmu::cosim::importer::{ExtractLimits, Fmu};
use ipm_fmu::cosim::{run_system, CosimError, SystemSpec};

fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(dir) = std::env::var_os("IPM_FMU_DIR") {
            return PathBuf::from(dir);
        }
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cosim_hardening_fmus");
        ipm_fmu::package::build_and_package(&dir).expect("build and package the FMUs");
        dir
    })
}

/// The shared library inside LIPPFM.fmu.
fn lippfm_library() -> &'static [u8] {
    static LIB: OnceLock<Vec<u8>> = OnceLock::new();
    LIB.get_or_init(|| {
        let file = fs::File::open(fmu_dir().join("LIPPFM.fmu")).expect("LIPPFM.fmu");
        let mut zip = zip::ZipArchive::new(file).expect("a zip");
        let mut entry = zip
            .by_name("binaries/linux64/LIPPFM.so")
            .expect("the library entry");
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).expect("read the library");
        bytes
    })
}

enum Entry<'a> {
    File(&'a str, &'a [u8]),
    Symlink(&'a str, &'a str),
}

fn zip_bytes(entries: &[Entry<'_>]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for e in entries {
        match e {
            Entry::File(name, data) => {
                zip.start_file(*name, options).expect("start entry");
                zip.write_all(data).expect("write entry");
            }
            Entry::Symlink(name, target) => {
                zip.add_symlink(*name, *target, options)
                    .expect("symlink entry");
            }
        }
    }
    zip.finish().expect("finish zip").into_inner()
}

fn write_zip(path: &Path, entries: &[Entry<'_>]) {
    fs::write(path, zip_bytes(entries)).expect("write archive");
}

fn lippfm_description(identifier: &str) -> String {
    ipm_fmu::package::model_description(ModelKind::Lippfm).replace(
        "modelIdentifier=\"LIPPFM\"",
        &format!("modelIdentifier=\"{identifier}\""),
    )
}

/// Fault.fmu: tests/data/fault_fmu.c compiled with the system C compiler (the one Rust links
/// with). `fail_at` makes fmi2DoStep number N fail, a negative `u` makes fmi2SetReal fail; both
/// log the reason, as a real FMU does.
fn fault_fmu(variable_step: bool) -> PathBuf {
    // Built once for all tests (they run in parallel and must not rewrite a file another reads).
    static FMUS: OnceLock<[PathBuf; 2]> = OnceLock::new();
    FMUS.get_or_init(|| [package_fault(false), package_fault(true)])[usize::from(variable_step)]
        .clone()
}

fn package_fault(variable_step: bool) -> PathBuf {
    static LIB: OnceLock<PathBuf> = OnceLock::new();
    let lib = LIB.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fault_fmu");
        fs::create_dir_all(&dir).expect("fault folder");
        let lib = dir.join("Fault.so");
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/fault_fmu.c");
        let status = Command::new(std::env::var_os("CC").unwrap_or_else(|| "cc".into()))
            .args(["-shared", "-fPIC", "-O1", "-o"])
            .arg(&lib)
            .arg(&src)
            .status()
            .expect("the C compiler (cc) runs: it is needed to build tests/data/fault_fmu.c");
        assert!(status.success(), "cc failed on {}", src.display());
        lib
    });
    let so = fs::read(lib).expect("Fault.so");
    let xml = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Fault" guid="{{fault-1}}">
  <CoSimulation modelIdentifier="Fault" canHandleVariableCommunicationStepSize="{variable_step}"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="1" causality="parameter" variability="fixed"><Integer start="-1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"#
    );
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("fault_fmu")
        .join(format!("Fault-{variable_step}.fmu"));
    write_zip(
        &path,
        &[
            Entry::File("modelDescription.xml", xml.as_bytes()),
            Entry::File("binaries/linux64/Fault.so", &so),
        ],
    );
    path
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            let row: Vec<f64> = l.split(',').map(|v| v.parse().expect("number")).collect();
            assert_eq!(row.len(), header.len(), "a complete row: {l}");
            row
        })
        .collect();
    (header, rows)
}

fn is_empty_dir(dir: &Path) -> bool {
    fs::read_dir(dir).map_or(true, |mut d| d.next().is_none())
}

// ---------------------------------------------------------------------------------------------
// The ipm binary as a subprocess.

struct Outcome {
    status: ExitStatus,
    stdout: String,
    stderr: String,
}

impl Outcome {
    fn describe(&self) -> String {
        format!(
            "status {:?}\nstdout: {}\nstderr: {}",
            self.status, self.stdout, self.stderr
        )
    }

    /// Ended by itself (no signal), with 0 or ipm's error code 2 and an error line, no panic.
    fn assert_clean(&self, what: &str) {
        assert_eq!(
            self.status.signal(),
            None,
            "{what}: killed by a signal\n{}",
            self.describe()
        );
        let code = self.status.code();
        assert!(
            matches!(code, Some(0 | 2)),
            "{what}: exit code\n{}",
            self.describe()
        );
        assert!(
            !self.stderr.contains("panicked"),
            "{what}: panic\n{}",
            self.describe()
        );
        if code == Some(2) {
            assert!(
                self.stderr.contains("error: "),
                "{what}: no error line\n{}",
                self.describe()
            );
        }
    }

    fn assert_error(&self, what: &str, needle: &str) {
        self.assert_clean(what);
        assert_eq!(
            self.status.code(),
            Some(2),
            "{what}: should fail\n{}",
            self.describe()
        );
        assert!(
            self.stderr.contains(needle),
            "{what}: expected `{needle}`\n{}",
            self.describe()
        );
    }
}

fn signal(pid: u32, name: &str) {
    let ok = Command::new("kill")
        .args(["-s", name, &pid.to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill -s {name} {pid}");
}

/// Runs `ipm ARGS` with TMPDIR set to `tmpdir`; `during` runs while it is alive (it gets the
/// PID). After `timeout` the process gets SIGTERM, and SIGKILL 10 s later: a hang fails here.
fn ipm_with(
    args: &[OsString],
    tmpdir: &Path,
    timeout: Duration,
    during: impl FnOnce(u32),
) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ipm"))
        .args(args)
        .env("TMPDIR", tmpdir)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start ipm");
    let pid = child.id();
    fn drain(mut r: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    }
    let out_t = drain(child.stdout.take().expect("stdout"));
    let err_t = drain(child.stderr.take().expect("stderr"));
    during(pid);
    let start = Instant::now();
    let mut termed = false;
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        let waited = start.elapsed();
        if !termed && waited > timeout {
            signal(pid, "TERM");
            termed = true;
        }
        if waited > timeout + Duration::from_secs(10) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("ipm {args:?} hung: no exit 10 s after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Outcome {
        status,
        stdout: out_t.join().unwrap_or_default(),
        stderr: err_t.join().unwrap_or_default(),
    }
}

fn ipm(args: &[OsString], tmpdir: &Path, timeout: Duration) -> Outcome {
    ipm_with(args, tmpdir, timeout, |_| {})
}

fn args(items: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    items.iter().map(|a| a.as_ref().to_os_string()).collect()
}

/// `ipm cosim SYSTEM --out OUT` where SYSTEM holds `text` (FMUS replaced by the FMU folder).
fn cosim_text(dir: &Path, text: &str, timeout: Duration) -> (Outcome, PathBuf) {
    let system = dir.join("system.txt");
    fs::write(
        &system,
        text.replace("FMUS", &fmu_dir().display().to_string()),
    )
    .unwrap();
    let out = dir.join("out.csv");
    let tmp = dir.join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    let o = ipm(&args(&[&"cosim", &system, &"--out", &out]), &tmp, timeout);
    assert!(
        is_empty_dir(&tmp),
        "extraction folder left behind: {:?}",
        fs::read_dir(&tmp).map(|d| d.count())
    );
    (o, out)
}

const T: Duration = Duration::from_secs(60);

// ---------------------------------------------------------------------------------------------
// The step grid.

#[test]
fn a_stop_off_the_step_grid_ends_on_stop_with_a_shortened_last_step() {
    // 4 s / 1.5 ms = 2666.67 steps: 2666 steps of 1.5 ms, then one of 1 ms onto t = 4 exactly.
    // The old master stepped past the stop, the FMU refused and nothing was written.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "fmu plant {}/LIPPFM.fmu\nset plant.init.xd0 = 0.2\nstep 0.0015\nstop 4\n",
        fmu_dir().display()
    );
    let spec = SystemSpec::parse(&text, dir.path(), "system.txt").unwrap();
    let csv = dir.path().join("out.csv");
    let work = dir.path().join("work");
    let res = run_system(&spec, &csv, &work).expect("runs to the stop");
    assert_eq!(res.steps, 2667);
    assert_eq!(res.end_time, 4.0);
    assert!(is_empty_dir(&work), "the extraction folder is removed");
    let (header, rows) = csv_rows(&csv);
    assert_eq!(rows.len(), 2668);
    assert_eq!(rows[2666][0], 2666.0 * 0.0015);
    assert_eq!(rows[2667][0], 4.0);

    // The same steps taken by the core library: equal bit for bit, the short one included.
    let mut unit = ModelUnit::new(ModelKind::Lippfm);
    unit.xd0 = 0.2;
    unit.initialize(0.0).unwrap();
    let vars = model_variables(ModelKind::Lippfm);
    let col = header.iter().position(|h| h == "plant.com.x").unwrap();
    let vr = vars.iter().find(|v| v.name == "com.x").unwrap().vr;
    for k in 0..2667 {
        unit.do_step(if k < 2666 {
            0.0015
        } else {
            4.0 - 2666.0 * 0.0015
        })
        .unwrap();
    }
    assert_eq!(
        unit.get_real(vr).unwrap().to_bits(),
        rows[2667][col].to_bits()
    );
}

#[test]
fn an_fmu_that_cannot_vary_its_step_makes_an_off_grid_stop_an_error_before_stepping() {
    let dir = tempfile::tempdir().unwrap();
    let fixed = fault_fmu(false);
    let run = |step: &str| {
        let text = format!("fmu f {}\nstep {step}\nstop 1\n", fixed.display());
        let spec = SystemSpec::parse(&text, dir.path(), "system.txt").unwrap();
        run_system(&spec, &dir.path().join("o.csv"), &dir.path().join("w"))
    };
    let err = run("0.3").expect_err("0.3 does not divide 1").to_string();
    for needle in [
        "0.3",
        "canHandleVariableCommunicationStepSize",
        "e.g. 0.25 s",
        "line 1",
    ] {
        assert!(err.contains(needle), "`{needle}` in: {err}");
    }
    assert!(
        !dir.path().join("o.csv").exists(),
        "refused before the first row"
    );
    assert_eq!(run("0.25").expect("divides").steps, 4);
}

#[test]
fn absurd_grids_are_refused_before_anything_is_loaded() {
    // The FMU path does not exist: these must fail on the grid, before any loading.
    for (grid, needles) in [
        (
            "step 0.001\nstop 1e300",
            &["1e300", "1e303", "more than the 100000000"][..],
        ),
        (
            "step 1e-300\nstop 4",
            &["1e-300", "e300 communication steps"][..],
        ),
        (
            "step 10\nstop 4",
            &["`step` 10 s is longer than the run", "= 4 s"][..],
        ),
        (
            "start -1e308\nstep 1\nstop 1e308",
            &["do not make a run", "-1e308"][..],
        ),
        (
            "step 1e-5\nstop 1000.5",
            &["is 100049999.99999999 communication steps"][..],
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let text = format!("fmu a missing.fmu\n{grid}\n");
        let spec = SystemSpec::parse(&text, dir.path(), "system.txt").unwrap();
        let err =
            run_system(&spec, &dir.path().join("o.csv"), &dir.path().join("w")).expect_err(grid);
        assert!(matches!(err, CosimError::Grid { .. }), "{grid}: {err}");
        let msg = err.to_string();
        for n in needles {
            assert!(msg.contains(n), "{grid}: `{n}` in: {msg}");
        }
    }
    // Through the command line: exit 2, where `step 10` with `stop 4` said "0 steps", exit 0.
    let dir = tempfile::tempdir().unwrap();
    let (o, _) = cosim_text(dir.path(), "fmu a FMUS/LIPPFM.fmu\nstep 10\nstop 4\n", T);
    o.assert_error("step 10, stop 4", "longer than the run");
}

// ---------------------------------------------------------------------------------------------
// Failures and signals keep the rows.

#[test]
fn a_failing_step_keeps_its_rows_and_gives_the_fmus_reason_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let fault = fault_fmu(true);
    let text = format!(
        "# a unit that fails at its step 250\nfmu f {}\nset f.fail_at = 250\nstep 0.01\nstop 10\n",
        fault.display()
    );
    let spec = SystemSpec::parse(&text, dir.path(), "system.txt").unwrap();
    let csv = dir.path().join("out.csv");
    let work = dir.path().join("work");
    let err = run_system(&spec, &csv, &work).expect_err("step 250 fails");
    assert_eq!(err.kept().map(|(_, rows)| rows), Some(251));
    let msg = err.to_string();
    for needle in [
        "system.txt:2: fmi2DoStep from t = 2.5 s by h = 0.01 s",
        "f: fmi2DoStep returned Error: injected failure at step 250 (t = 2.5 s)",
        "the 251 rows up to t = 2.5 s are kept in",
    ] {
        assert!(msg.contains(needle), "`{needle}` in: {msg}");
    }
    let (header, rows) = csv_rows(&csv);
    assert_eq!(header, ["time", "f.y"]);
    assert_eq!(rows.len(), 251);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0], 0.01 * k as f64);
        // y is the unit's time after its last step: t_{k-1} + h.
        let y = if k == 0 { 0.0 } else { rows[k - 1][0] + 0.01 };
        assert_eq!(row[1], y, "t = {}", row[0]);
    }
    assert!(
        is_empty_dir(&work),
        "the extraction folder is removed after a failure"
    );

    // A failing `set` names its line, the value and the FMU's reason, and writes nothing.
    let text = format!(
        "fmu f {}\nstep 0.1\nset f.u = -1\nstop 1\n",
        fault.display()
    );
    let spec = SystemSpec::parse(&text, dir.path(), "system.txt").unwrap();
    let csv2 = dir.path().join("set.csv");
    let msg = run_system(&spec, &csv2, &work)
        .expect_err("u < 0")
        .to_string();
    assert!(
        msg.contains("system.txt:3: setting `f.u` to `-1`: f: fmi2SetReal returned Error: u = -1 must not be negative"),
        "{msg}"
    );
    assert!(!csv2.exists());
}

#[test]
fn a_failed_run_from_the_command_line_keeps_and_records_its_rows() {
    let dir = tempfile::tempdir().unwrap();
    let fault = fault_fmu(true);
    let system = dir.path().join("system.txt");
    fs::write(
        &system,
        format!(
            "fmu f {}\nset f.fail_at = 40\nstep 0.01\nstop 1\n",
            fault.display()
        ),
    )
    .unwrap();
    let (out, mcap) = (dir.path().join("out.csv"), dir.path().join("out.mcap"));
    let tmp = dir.path().join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    let o = ipm(
        &args(&[
            &"cosim",
            &system,
            &"--out",
            &out,
            &"--record-mcap",
            &mcap,
            &"--run",
            &"fault",
        ]),
        &tmp,
        T,
    );
    o.assert_error("failing step", "injected failure at step 40");
    assert!(
        o.stderr.contains("the 41 rows up to t = 0.4 s are kept"),
        "{}",
        o.describe()
    );
    assert_eq!(csv_rows(&out).1.len(), 41);
    assert!(
        o.stdout.contains("recorded 41 communication points"),
        "{}",
        o.describe()
    );
    assert!(fs::metadata(&mcap).is_ok_and(|m| m.len() > 0));
    assert!(is_empty_dir(&tmp));
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn interrupted_run_keeps_its_rows(sig: &str) {
    // 1e8 steps (the most allowed): it would run for hours.
    let dir = tempfile::tempdir().unwrap();
    let system = dir.path().join("system.txt");
    fs::write(
        &system,
        format!(
            "fmu plant {}/LIPPFM.fmu\nset plant.init.xd0 = 0.1\nstep 1e-5\nstop 1000\n",
            fmu_dir().display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out.csv");
    let tmp = dir.path().join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    let mut rss = (0, 0);
    let o = ipm_with(
        &args(&[&"cosim", &system, &"--out", &out]),
        &tmp,
        T,
        |pid| {
            let start = Instant::now();
            while fs::metadata(&out).map_or(0, |m| m.len()) < 1 << 20 {
                assert!(start.elapsed() < T, "no rows after {T:?}");
                std::thread::sleep(Duration::from_millis(20));
            }
            rss.0 = rss_kib(pid).unwrap_or(0);
            // Memory must not grow with the run (the old master kept every row: ~16 MB/s).
            std::thread::sleep(Duration::from_millis(1500));
            rss.1 = rss_kib(pid).unwrap_or(0);
            signal(pid, sig);
        },
    );
    o.assert_error(
        sig,
        "interrupted (SIGINT, SIGTERM or SIGHUP) after the communication point",
    );
    let kept: u64 = o
        .stderr
        .split("; the ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("row count in: {}", o.stderr));
    let (_, rows) = csv_rows(&out);
    assert_eq!(
        rows.len() as u64,
        kept,
        "the CSV holds the rows the error reports"
    );
    assert!(kept > 10_000, "{kept} rows");
    for (k, row) in rows.iter().enumerate().step_by(997) {
        assert_eq!(row[0], k as f64 * 1e-5);
    }
    assert!(
        is_empty_dir(&tmp),
        "the extraction folder is removed on {sig}"
    );
    assert!(
        rss.0 > 0 && rss.1 < rss.0 + 8 * 1024,
        "RSS {} kB -> {} kB in 1.5 s",
        rss.0,
        rss.1
    );
    eprintln!("{sig}: {kept} rows kept; RSS {} kB -> {} kB", rss.0, rss.1);
}

#[test]
fn sigint_ends_the_run_with_every_row_written() {
    interrupted_run_keeps_its_rows("INT");
}

#[test]
fn sigterm_ends_the_run_with_every_row_written() {
    interrupted_run_keeps_its_rows("TERM");
}

// ---------------------------------------------------------------------------------------------
// Outputs and inputs.

#[test]
fn out_naming_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("LIPPFM.fmu");
    fs::copy(fmu_dir().join("LIPPFM.fmu"), &fmu).unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&fmu, &link).unwrap();
    let system = dir.path().join("system.txt");
    fs::write(&system, "fmu p LIPPFM.fmu\nstep 0.01\nstop 0.1\n").unwrap();
    let before = (fs::read(&fmu).unwrap(), fs::read(&system).unwrap());
    let tmp = dir.path().join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    for (out, needle) in [
        (&fmu, "the FMU of instance `p`"),
        (&link, "the FMU of instance `p`"),
        (&system, "the connection file"),
    ] {
        let o = ipm(&args(&[&"cosim", &system, &"--out", out]), &tmp, T);
        o.assert_error("--out an input", needle);
        assert!(o.stderr.contains("refused"), "{}", o.describe());
    }
    assert_eq!(
        before,
        (fs::read(&fmu).unwrap(), fs::read(&system).unwrap())
    );
    let o = ipm(
        &args(&[&"cosim", &system, &"--out", &dir.path().join("ok.csv")]),
        &tmp,
        T,
    );
    o.assert_clean("a real output");
    assert_eq!(o.status.code(), Some(0), "{}", o.describe());
    assert!(is_empty_dir(&tmp));
}

#[test]
fn a_fifo_or_a_folder_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.fmu");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    fs::create_dir(dir.path().join("folder.fmu")).unwrap();
    // A hang ends in SIGTERM at the timeout, without the message: no wall-clock assertion
    // (the machine may be busy), the timeout bounds the test.
    for (name, needle) in [("pipe.fmu", "is a FIFO"), ("folder.fmu", "is a directory")] {
        let (o, _) = cosim_text(
            dir.path(),
            &format!(
                "fmu a {}\nstep 0.1\nstop 1\n",
                dir.path().join(name).display()
            ),
            T,
        );
        o.assert_error(name, needle);
    }
    // The connection file itself.
    let tmp = dir.path().join("tmp");
    let o = ipm(
        &args(&[&"cosim", &fifo, &"--out", &dir.path().join("o.csv")]),
        &tmp,
        T,
    );
    o.assert_error("a FIFO as connection file", "is a FIFO, not a regular file");
}

// ---------------------------------------------------------------------------------------------
// Archives that lie.

fn assert_archive_refused(dir: &Path, name: &str, entries: &[Entry<'_>], needle: &str) {
    let fmu = dir.join(name);
    write_zip(&fmu, entries);
    let (o, out) = cosim_text(
        dir,
        &format!("fmu a {}\nstep 0.01\nstop 0.1\n", fmu.display()),
        Duration::from_secs(30),
    );
    o.assert_error(name, needle);
    assert!(!out.exists(), "{name}: no CSV");
}

#[test]
fn a_truncated_library_is_refused_not_a_sigbus() {
    let dir = tempfile::tempdir().unwrap();
    let lib = lippfm_library();
    let xml = lippfm_description("LIPPFM");
    for cut in [lib.len() / 2, lib.len() - 1, 4096, 64, 10, 0] {
        let name = format!("cut{cut}.fmu");
        let needle = "not a complete ELF file";
        assert_archive_refused(
            dir.path(),
            &name,
            &[
                Entry::File("modelDescription.xml", xml.as_bytes()),
                Entry::File("binaries/linux64/LIPPFM.so", &lib[..cut]),
            ],
            needle,
        );
    }
}

#[test]
fn symbolic_links_traversal_and_path_identifiers_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let lib = lippfm_library();
    let xml = lippfm_description("LIPPFM");
    let md = Entry::File("modelDescription.xml", xml.as_bytes());
    let so = Entry::File("binaries/linux64/LIPPFM.so", lib);
    assert_archive_refused(
        dir.path(),
        "md_link.fmu",
        &[
            Entry::Symlink("modelDescription.xml", "/etc/passwd"),
            Entry::File("binaries/linux64/LIPPFM.so", lib),
        ],
        "entry `modelDescription.xml` is a symbolic link",
    );
    assert_archive_refused(
        dir.path(),
        "so_link.fmu",
        &[
            Entry::File("modelDescription.xml", xml.as_bytes()),
            Entry::Symlink(
                "binaries/linux64/LIPPFM.so",
                "/usr/lib/x86_64-linux-gnu/libc.so.6",
            ),
        ],
        "is a symbolic link",
    );
    let escape = dir.path().join("escaped.txt");
    assert_archive_refused(
        dir.path(),
        "slip.fmu",
        &[
            md,
            so,
            Entry::File(&format!("../../../../../../{}", escape.display()), b"x"),
        ],
        "climbs out with `..`",
    );
    assert!(!escape.exists());
    // A modelIdentifier that is a path would load a library outside the archive.
    let outside = dir.path().join("Outside");
    fs::write(outside.with_extension("so"), lib).unwrap();
    for id in [
        "../../../../../../../../".to_string() + &outside.display().to_string(),
        outside.display().to_string(),
        "a/b".into(),
    ] {
        let xml = lippfm_description(&id);
        assert_archive_refused(
            dir.path(),
            "ident.fmu",
            &[
                Entry::File("modelDescription.xml", xml.as_bytes()),
                Entry::File("binaries/linux64/LIPPFM.so", lib),
            ],
            "is not a C identifier",
        );
    }
}

/// Extracts `archive` with small limits; the error text and the bytes on disk afterwards.
fn extract_small(archive: Vec<u8>, limits: ExtractLimits) -> (String, u64) {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("a.fmu");
    fs::write(&fmu, archive).unwrap();
    let out = dir.path().join("x");
    let err = match Fmu::load_with(&fmu, &out, &limits) {
        Ok(_) => panic!("extraction should be refused"),
        Err(e) => e.to_string(),
    };
    fn size(p: &Path) -> u64 {
        fs::read_dir(p).map_or(0, |d| {
            d.flatten()
                .map(|e| match e.file_type() {
                    Ok(t) if t.is_dir() => size(&e.path()),
                    _ => e.metadata().map_or(0, |m| m.len()),
                })
                .sum()
        })
    }
    (err, size(&out))
}

#[test]
fn extraction_stops_at_its_limits_counting_bytes_written() {
    let limits = ExtractLimits {
        max_entries: 10,
        max_entry_bytes: 1 << 20,
        max_total_bytes: 3 << 19,
    };
    let zeros = vec![0u8; 2 << 20];
    // One entry expanding past the per-entry limit (2 MiB of zeros: a 2 kB archive).
    let (err, written) = extract_small(zip_bytes(&[Entry::File("big.bin", &zeros)]), limits);
    assert!(
        err.contains("entry `big.bin` expands to more than 1048576 bytes"),
        "{err}"
    );
    assert!(written <= (1 << 20) + 1, "{written} bytes written");

    // The same entry with headers claiming 100 bytes: the bytes written are what counts.
    let mut lying = zip_bytes(&[Entry::File("big.bin", &zeros)]);
    let mut patched = 0;
    for (sig, at) in [(b"PK\x03\x04", 22), (b"PK\x01\x02", 24)] {
        let pos = lying.windows(4).position(|w| w == sig).expect("header");
        lying[pos + at..pos + at + 4].copy_from_slice(&100u32.to_le_bytes());
        patched += 1;
    }
    assert_eq!(patched, 2);
    let (err, written) = extract_small(lying, limits);
    assert!(err.contains("big.bin"), "{err}");
    assert!(written <= (1 << 20) + 1, "{written} bytes written");

    // Several entries within the per-entry limit that together pass the total.
    let part = vec![0u8; 700 << 10];
    let (err, written) = extract_small(
        zip_bytes(&[
            Entry::File("a", &part),
            Entry::File("b", &part),
            Entry::File("c", &part),
        ]),
        limits,
    );
    assert!(
        err.contains("entry `c`") && err.contains("1572864 bytes in all"),
        "{err}"
    );
    assert!(written <= (3 << 19) + 1, "{written} bytes written");

    // Too many entries.
    let names: Vec<String> = (0..11).map(|i| format!("f{i}")).collect();
    let entries: Vec<Entry<'_>> = names.iter().map(|n| Entry::File(n, b"x")).collect();
    let (err, written) = extract_small(zip_bytes(&entries), limits);
    assert!(
        err.contains("11 entries, more than the 10 allowed"),
        "{err}"
    );
    assert_eq!(written, 0);
}

// ---------------------------------------------------------------------------------------------
// Fuzz: mutated connection files.

/// SplitMix64: a fixed seed gives the same mutations on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

const HOSTILE_TOKENS: &[&str] = &[
    "",
    "0",
    "-0",
    "-1",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-308",
    "1e300",
    "1e-300",
    "4.0000000001",
    "0x10",
    "1_000",
    "true",
    "false",
    "\"",
    "\"\"",
    "..",
    "/",
    "../../etc/passwd",
    "/dev/zero",
    "/etc/passwd",
    "a.b.c",
    "é",
    "\t",
    "#",
    "->",
    "=",
    "%s%s%n",
    "engine",
    "plant_x.",
    ".x",
    "\u{feff}",
    "\0",
];

const HOSTILE_LINES: &[&str] = &[
    "step 0",
    "stop -1",
    "start 5",
    "record engine.nope",
    "record plant_y.com.x",
    "connect engine.cmd.cop.x -> engine.plant.x",
    "connect plant_x.com.x -> plant_y.input.cop",
    "connect plant_x.fallen -> engine.plant.x",
    "fmu zero /dev/zero",
    "fmu pw /etc/passwd",
    "fmu dir /tmp",
    "fmu ../x FMUS/LIPPFM.fmu",
    "fmu plant_x FMUS/LIPPFM.fmu",
    "set plant_x.strategy = \"\"",
    "set plant_x.strategy = nonsense",
    "set engine.command.vx = 1e308",
    "set engine.command.t_ss = 0",
    "set engine.command.t_ds = -1",
    "set plant_x.init.xd0 = nan",
    "set plant_x.robot.zc = -1",
    "set engine.engine.model = ../../x",
    "set engine.stop_on_fall = true",
    "set plant_y.stop_on_fall = true",
    "set plant_x.com.x = 1",
    "\u{feff}step 0.001",
    "step 0.0015",
    "step 0.07",
];

fn mutate(base: &[String], rng: &mut Rng) -> String {
    let mut lines = base.to_vec();
    for _ in 0..1 + rng.below(3) {
        let n = lines.len();
        let i = rng.below(n);
        match rng.below(7) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(rng.below(n), l);
            }
            2 => lines.swap(i, rng.below(n)),
            3 => {
                // Replace one token of a statement.
                let mut words: Vec<String> = lines[i].split(' ').map(str::to_string).collect();
                let w = rng.below(words.len());
                words[w] = rng.pick(HOSTILE_TOKENS).to_string();
                lines[i] = words.join(" ");
            }
            4 => {
                // Cut a line short.
                let l = &lines[i];
                let cut = rng.below(l.len() + 1);
                lines[i] = l.chars().take(cut).collect();
            }
            5 => {
                // A byte of noise somewhere in a line.
                let noise =
                    *rng.pick(&['\u{0}', '\u{7}', '\r', '=', '.', '>', '"', 'ß', '\u{202e}']);
                let mut chars: Vec<char> = lines[i].chars().collect();
                let at = rng.below(chars.len() + 1);
                chars.insert(at, noise);
                lines[i] = chars.into_iter().collect();
            }
            _ => {
                let l = rng
                    .pick(HOSTILE_LINES)
                    .replace("FMUS", &fmu_dir().display().to_string());
                lines.insert(rng.below(n + 1), l);
            }
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn mutated_connection_files_end_in_success_or_a_clear_error() {
    let example = fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/cosim/walking_lippfm.txt"),
    )
    .unwrap();
    // The shipped system, 0.2 s long, statements only (comments would dilute the mutations).
    let base: Vec<String> = example
        .replace("../../out/fmu", &fmu_dir().display().to_string())
        .replace("stop 4", "stop 0.2")
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path().join("tmp");
    fs::create_dir_all(&tmp).unwrap();
    let mut rng = Rng(0x1d_2026_c051);
    let (mut ok, mut failed) = (0, 0);
    let started = Instant::now();
    for case in 0..48 {
        let text = mutate(&base, &mut rng);
        let system = dir.path().join(format!("case{case}.txt"));
        fs::write(&system, &text).unwrap();
        let out = dir.path().join(format!("case{case}.csv"));
        let o = ipm(
            &args(&[&"cosim", &system, &"--out", &out]),
            &tmp,
            Duration::from_secs(30),
        );
        let what = format!("case {case}:\n{text}");
        o.assert_clean(&what);
        if o.status.code() == Some(0) {
            ok += 1;
            let (_, rows) = csv_rows(&out);
            assert!(!rows.is_empty(), "{what}");
        } else {
            failed += 1;
            // One line that names the problem: a file, an FMU or a value, never a bare code.
            let line = o
                .stderr
                .lines()
                .find(|l| l.starts_with("error: "))
                .unwrap_or_default();
            assert!(
                line.len() > "error: ".len() + 10,
                "{what}\n{}",
                o.describe()
            );
        }
        assert!(is_empty_dir(&tmp), "{what}: extraction folder left");
    }
    eprintln!(
        "fuzz: {ok} ran, {failed} refused or failed cleanly in {:?}",
        started.elapsed()
    );
    assert!(
        ok > 0 && failed > 0,
        "{ok} ok, {failed} failed: the mutations test both paths"
    );
}
