//! `ipm view`: finds the Rerun viewer (the `rerun` executable of the `rerun-sdk` Python package,
//! at the version of our Rerun crates) and starts it on a recording or as a live target.
//!
//! Rerun's own servers bind every interface unless told otherwise; every command built here
//! passes `--bind` (loopback by default) so nothing listens beyond this machine by accident.

use std::ffi::OsString;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use re_log_encoding::DecoderApp;

/// The viewer version our recordings are written for: that of the `re_sdk` crate we link.
pub const VIEWER_VERSION: &str = "0.36.3";

/// How long one step of loading a URDF with the viewer's command line may take.
const URDF_STEP_TIMEOUT: Duration = Duration::from_secs(120);

/// The environment variable that names the viewer executable, overriding the search on `PATH`.
pub const VIEWER_ENV: &str = "IPM_RERUN";

/// Why the viewer could not be found or started.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// No `rerun` executable, or one at another version.
    #[error(
        "{found}; install the viewer with `pip install rerun-sdk=={VIEWER_VERSION}` (the version \
         of ipm's Rerun crates), or set {VIEWER_ENV} to its `rerun` executable"
    )]
    Missing {
        /// What was found instead.
        found: String,
    },
    /// The recording to open is not there.
    #[error("{}: {reason}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A `--bind` address that is not an IP address.
    #[error("--bind `{0}` is not an IP address (e.g. 127.0.0.1)")]
    Bind(String),
    /// Starting or waiting for the viewer failed.
    #[error("the Rerun viewer ({program}): {reason}")]
    Run {
        /// The executable.
        program: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// What the viewer shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A recording: one of our `.rrd` files (layout included), or an `.mcap` file (or the robot's
    /// `.urdf`), which Rerun opens with its own loader.
    File(PathBuf),
    /// Nothing yet: the viewer's gRPC server waits for a stream (`--rerun-connect`).
    Live,
}

/// How the viewer runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewOptions {
    /// Rerun's web viewer served over HTTP instead of a native window.
    pub web: bool,
    /// The address the viewer's servers bind.
    pub bind: String,
    /// The gRPC server's port (what SDKs stream to).
    pub port: u16,
    /// The web viewer's HTTP port (with `web`).
    pub web_port: u16,
}

impl ViewOptions {
    fn bind_ip(&self) -> Result<IpAddr, ViewError> {
        self.bind
            .parse()
            .map_err(|_| ViewError::Bind(self.bind.clone()))
    }

    /// The address to reach the servers at: the bound one, or loopback when every interface is.
    fn reach(&self) -> IpAddr {
        match self.bind_ip() {
            Ok(IpAddr::V4(v4)) if v4.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
            Ok(IpAddr::V6(v6)) if v6.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
            Ok(ip) => ip,
            Err(_) => IpAddr::V4(Ipv4Addr::LOCALHOST),
        }
    }

    fn host(&self) -> String {
        match self.reach() {
            IpAddr::V6(v6) => format!("[{v6}]"),
            ip => ip.to_string(),
        }
    }

    /// The gRPC URL a recording stream connects to.
    pub fn grpc_url(&self) -> String {
        format!("rerun+http://{}:{}/proxy", self.host(), self.port)
    }

    /// The web viewer's URL, connected to the gRPC server.
    pub fn web_url(&self) -> String {
        format!(
            "http://{}:{}/?url={}",
            self.host(),
            self.web_port,
            self.grpc_url().replace('+', "%2B")
        )
    }

    /// The viewer's arguments for `source`.
    pub fn viewer_args(&self, source: &Source) -> Result<Vec<OsString>, ViewError> {
        self.bind_ip()?;
        let mut args: Vec<OsString> = vec![
            "--bind".into(),
            self.bind.clone().into(),
            "--port".into(),
            self.port.to_string().into(),
        ];
        if self.web {
            args.extend([
                "--web-viewer".into(),
                "--web-viewer-port".into(),
                self.web_port.to_string().into(),
            ]);
        }
        if let Source::File(path) = source {
            check_recording(path)?;
            args.push(path.clone().into_os_string());
        }
        Ok(args)
    }
}

/// The recording id of an `.rrd` file: that of its first recording store.
pub fn recording_id(rrd: &Path) -> Result<String, ViewError> {
    let err = |reason: String| ViewError::File {
        path: rrd.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(rrd).map_err(|e| err(e.to_string()))?;
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.map_err(|e| err(format!("not a Rerun recording: {e}")))?;
        let store = msg.store_id();
        if store.is_recording() {
            return Ok(store.recording_id().to_string());
        }
    }
    Err(err("holds no recording".into()))
}

fn check_recording(path: &Path) -> Result<(), ViewError> {
    let err = |reason: &str| ViewError::File {
        path: path.to_path_buf(),
        reason: reason.into(),
    };
    let meta = std::fs::metadata(path).map_err(|e| err(&e.to_string()))?;
    if !meta.is_file() {
        return Err(err("not a regular file"));
    }
    match path.extension().and_then(|e| e.to_str()) {
        // A URDF (the walking robot, out/walking/robot.urdf) opens in Rerun's URDF loader.
        Some("rrd" | "mcap" | "urdf") => Ok(()),
        _ => Err(err("not a recording: give an .rrd, .mcap or .urdf file")),
    }
}

/// The Rerun viewer executable, at [`VIEWER_VERSION`].
#[derive(Debug, Clone)]
pub struct Viewer {
    program: PathBuf,
}

impl Viewer {
    /// `$IPM_RERUN`, else `rerun` on `PATH`; refused unless `--version` says [`VIEWER_VERSION`].
    pub fn find() -> Result<Self, ViewError> {
        let program = match std::env::var_os(VIEWER_ENV).filter(|v| !v.is_empty()) {
            Some(p) => PathBuf::from(p),
            None => on_path("rerun").ok_or_else(|| ViewError::Missing {
                found: "no `rerun` executable on PATH".into(),
            })?,
        };
        let program = bundled_binary(&program).unwrap_or(program);
        let out = Command::new(&program)
            .arg("--version")
            .stdin(Stdio::null())
            .output()
            .map_err(|e| ViewError::Missing {
                found: format!("cannot run {}: {e}", program.display()),
            })?;
        let text = String::from_utf8_lossy(&out.stdout);
        match version_of(&text) {
            Some(v) if v == VIEWER_VERSION => Ok(Viewer { program }),
            Some(v) => Err(ViewError::Missing {
                found: format!("{} is Rerun {v}", program.display()),
            }),
            None => Err(ViewError::Missing {
                found: format!("{} does not say it is Rerun", program.display()),
            }),
        }
    }

    /// The executable.
    pub fn program(&self) -> &Path {
        &self.program
    }

    /// Starts the viewer on `source`.
    pub fn spawn(&self, source: &Source, options: &ViewOptions) -> Result<Child, ViewError> {
        let args = options.viewer_args(source)?;
        Command::new(&self.program)
            .args(args)
            .stdin(Stdio::null())
            .spawn()
            .map_err(|e| self.run_error(e.to_string()))
    }

    /// A copy of `rrd` in `dir` with the robot of `urdf` in the same recording, read by Rerun's
    /// own URDF loader: the viewer's command line loads the URDF into a file of its own
    /// (`rerun --save`, its server bound to loopback on a free port), routes it to the
    /// recording's id (`rerun rrd route`) and merges the two (`rerun rrd merge`). The link frames
    /// the recording holds ([`crate::scene3d::frame_entity`]) then move the URDF's geometry.
    pub fn with_urdf(&self, rrd: &Path, urdf: &Path, dir: &Path) -> Result<PathBuf, ViewError> {
        check_recording(urdf)?;
        let id = recording_id(rrd)?;
        let raw = dir.join("robot.urdf.rrd");
        let routed = dir.join("robot.routed.rrd");
        let stem = rrd.file_stem().unwrap_or_default().to_string_lossy();
        let merged = dir.join(format!("{stem}.with-robot.rrd"));
        for f in [&raw, &routed, &merged] {
            let _ = std::fs::remove_file(f);
        }
        let steps: [Vec<OsString>; 3] = [
            vec![
                "--bind".into(),
                "127.0.0.1".into(),
                "--port".into(),
                "0".into(),
                "--save".into(),
                raw.clone().into(),
                urdf.into(),
            ],
            vec![
                "rrd".into(),
                "route".into(),
                "--application-id".into(),
                crate::ids::APPLICATION_ID.into(),
                "--recording-id".into(),
                id.into(),
                raw.clone().into(),
                "-o".into(),
                routed.clone().into(),
            ],
            vec![
                "rrd".into(),
                "merge".into(),
                rrd.into(),
                routed.clone().into(),
                "-o".into(),
                merged.clone().into(),
            ],
        ];
        for args in steps {
            self.run_bounded(&args, dir, URDF_STEP_TIMEOUT)?;
        }
        let _ = std::fs::remove_file(&raw);
        let _ = std::fs::remove_file(&routed);
        Ok(merged)
    }

    /// Runs the viewer's command line with `args` to its end, at most `timeout` (then it is
    /// ended: ours, by its PID); a failure names the command and the end of what it said.
    fn run_bounded(
        &self,
        args: &[OsString],
        dir: &Path,
        timeout: Duration,
    ) -> Result<(), ViewError> {
        let what = args
            .iter()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ");
        let log = dir.join("rerun-step.log");
        let err_file = std::fs::File::create(&log).map_err(|e| self.run_error(e.to_string()))?;
        let mut child = Command::new(&self.program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(err_file)
            .spawn()
            .map_err(|e| self.run_error(e.to_string()))?;
        let start = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) if start.elapsed() > timeout => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(self.run_error(format!(
                        "`{what}` did not finish in {} s",
                        timeout.as_secs()
                    )));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => return Err(self.run_error(e.to_string())),
            }
        };
        if status.success() {
            return Ok(());
        }
        let said = std::fs::read_to_string(&log).unwrap_or_default();
        let tail: Vec<&str> = said.lines().rev().take(3).collect();
        Err(self.run_error(format!("`{what}` failed ({status}): {}", tail.join(" / "))))
    }

    fn run_error(&self, reason: String) -> ViewError {
        ViewError::Run {
            program: self.program.clone(),
            reason,
        }
    }

    /// Waits until the viewer started by [`Viewer::spawn`] accepts connections on its gRPC port
    /// (at most `timeout`); an early exit of the viewer is an error.
    pub fn wait_until_listening(
        &self,
        child: &mut Child,
        options: &ViewOptions,
        timeout: Duration,
    ) -> Result<(), ViewError> {
        let addr = SocketAddr::new(options.reach(), options.port);
        let start = Instant::now();
        loop {
            if let Some(status) = child
                .try_wait()
                .map_err(|e| self.run_error(e.to_string()))?
            {
                return Err(self.run_error(format!("ended before it listened ({status})")));
            }
            if TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_ok() {
                return Ok(());
            }
            if start.elapsed() > timeout {
                return Err(self.run_error(format!(
                    "not listening on {addr} after {} s",
                    timeout.as_secs()
                )));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// Watches the viewer started by [`Viewer::spawn`]: raises `closed` when it ends (its window
/// closed), and ends it when `end` is raised first (Ctrl-C, SIGTERM, the command finishing), so
/// the viewer never outlives the command that started it. Join the handle to wait for both.
pub fn watch(mut child: Child, closed: Arc<AtomicBool>, end: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || loop {
        match child.try_wait() {
            Ok(None) => {}
            Ok(Some(_)) | Err(_) => {
                closed.store(true, Ordering::SeqCst);
                return;
            }
        }
        if end.load(Ordering::SeqCst) {
            // Ours to end: this process started it, and `Child` holds its PID.
            let _ = child.kill();
            let _ = child.wait();
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    })
}

/// The version in `rerun --version` output (`rerun-cli 0.36.3 (...)`).
fn version_of(text: &str) -> Option<&str> {
    let mut words = text.split_whitespace();
    match words.next()? {
        "rerun-cli" | "rerun" => words.next(),
        _ => None,
    }
}

/// The viewer binary inside the `rerun-sdk` package when `program` is the package's Python entry
/// script (what pip puts on `PATH`): the script runs the binary as its child, so ending the
/// script would leave the viewer running. Asks the script's own interpreter where the package
/// is; `None` for anything else.
fn bundled_binary(program: &Path) -> Option<PathBuf> {
    let mut head = [0u8; 256];
    let n = std::io::Read::read(&mut std::fs::File::open(program).ok()?, &mut head).ok()?;
    let first = std::str::from_utf8(&head[..n]).ok()?.lines().next()?;
    let interpreter = first.strip_prefix("#!")?.split_whitespace().next()?;
    if !interpreter.contains("python") {
        return None;
    }
    let out = Command::new(interpreter)
        .args([
            "-c",
            "import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))",
        ])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .ok()?;
    let path = PathBuf::from(String::from_utf8(out.stdout).ok()?.trim());
    path.is_file().then_some(path)
}

fn on_path(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(web: bool, bind: &str) -> ViewOptions {
        ViewOptions {
            web,
            bind: bind.into(),
            port: 9876,
            web_port: 9090,
        }
    }

    #[test]
    fn every_command_binds_explicitly() {
        let args = options(true, "127.0.0.1")
            .viewer_args(&Source::Live)
            .expect("args");
        let text: Vec<_> = args
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            text,
            [
                "--bind",
                "127.0.0.1",
                "--port",
                "9876",
                "--web-viewer",
                "--web-viewer-port",
                "9090"
            ]
        );
        assert!(matches!(
            options(false, "localhost").viewer_args(&Source::Live),
            Err(ViewError::Bind(_))
        ));
    }

    #[test]
    fn urls_reach_loopback_when_every_interface_is_bound() {
        assert_eq!(
            options(false, "0.0.0.0").grpc_url(),
            "rerun+http://127.0.0.1:9876/proxy"
        );
        assert_eq!(
            options(false, "::").grpc_url(),
            "rerun+http://[::1]:9876/proxy"
        );
        assert_eq!(
            options(true, "127.0.0.1").web_url(),
            "http://127.0.0.1:9090/?url=rerun%2Bhttp://127.0.0.1:9876/proxy"
        );
    }

    #[test]
    fn reads_the_version_line() {
        assert_eq!(
            version_of("rerun-cli 0.36.3 (base lance) [rustc 1.95.0]\nVideo features: av1\n"),
            Some("0.36.3")
        );
        assert_eq!(version_of("something else 1.0"), None);
        assert_eq!(version_of(""), None);
    }

    #[test]
    fn refuses_what_is_not_a_recording() {
        let dir = tempfile::tempdir().expect("temp dir");
        let txt = dir.path().join("notes.txt");
        std::fs::write(&txt, "x").expect("write");
        let live = options(false, "127.0.0.1");
        for bad in [
            txt,
            dir.path().join("missing.rrd"),
            dir.path().to_path_buf(),
        ] {
            assert!(matches!(
                live.viewer_args(&Source::File(bad)),
                Err(ViewError::File { .. })
            ));
        }
    }
}
