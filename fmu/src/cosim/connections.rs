//! The connection file: which FMUs form the system and how their variables connect.
//!
//! A small line format (format 1), one statement per line, `#` starts a comment:
//!
//! ```text
//! fmu engine WalkingEngine.fmu          # instance name and path (relative to this file)
//! fmu plant  LIPPFM.fmu
//! set plant.strategy = external         # a parameter or input start value, by its declared type
//! connect engine.plant.cop -> plant.input.cop   # output -> input
//! step 0.001                            # communication step, s
//! start 0                               # start time, s (default 0)
//! stop 5                                # stop time, s
//! record plant.com.x                    # optional; default: every output of every FMU
//! ```
//!
//! A variable is `instance.name` (the name may itself contain dots). Names, types and causalities
//! are checked against the FMUs before the first step (see [`super::master`]).

use std::path::{Path, PathBuf};

/// A connection `from -> to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// Source instance.
    pub from_instance: String,
    /// Source variable (an output).
    pub from_var: String,
    /// Target instance.
    pub to_instance: String,
    /// Target variable (an input).
    pub to_var: String,
    /// Line in the file.
    pub line: usize,
}

/// A parsed system.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemSpec {
    /// The connection file's name as errors give it.
    pub file: String,
    /// The connection file itself, when read from one (`--out` may not overwrite it).
    pub path: Option<PathBuf>,
    /// `(instance, path)` in file order (also the stepping order).
    pub fmus: Vec<(String, PathBuf)>,
    /// The line of each `fmu` statement, in the order of `fmus`.
    pub fmu_lines: Vec<usize>,
    /// `(instance, variable, value text, line)`.
    pub sets: Vec<(String, String, String, usize)>,
    /// Connections.
    pub connections: Vec<Connection>,
    /// Communication step, s.
    pub step: f64,
    /// Start time, s.
    pub start: f64,
    /// Stop time, s.
    pub stop: f64,
    /// `(instance, variable, line)` to record; empty means every output.
    pub record: Vec<(String, String, usize)>,
    /// Stream every instance that has ipm's `telemetry.*` parameters (not from the file: set
    /// by `ipm cosim --publish`).
    pub stream: Option<StreamWiring>,
}

/// Where the instances of a co-simulation stream their outputs: the values given to each
/// instance's `telemetry.enabled`, `.endpoint`, `.run` and `.unit` (the instance name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamWiring {
    /// Zenoh endpoint the FMUs connect to (where `ipm record` listens).
    pub endpoint: String,
    /// Run id.
    pub run: String,
}

/// A problem in the connection file, with its line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct ConnectionError {
    /// File name.
    pub file: String,
    /// Line number (1-based; 0 for the whole file).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

fn split_var(text: &str) -> Option<(String, String)> {
    let (inst, var) = text.split_once('.')?;
    (!inst.is_empty() && !var.is_empty()).then(|| (inst.to_string(), var.to_string()))
}

impl SystemSpec {
    /// Most bytes a connection file may have (a system of thousands of connections is far
    /// smaller); `ipm cosim /dev/zero` would otherwise read until memory runs out.
    pub const MAX_BYTES: u64 = 16 << 20;

    /// Reads and parses a connection file (a regular file of at most [`Self::MAX_BYTES`]); FMU
    /// paths are resolved against its folder.
    pub fn read(path: &Path) -> Result<Self, ConnectionError> {
        use std::io::Read;
        let file = path.display().to_string();
        let fail = |message: String| ConnectionError {
            file: file.clone(),
            line: 0,
            message,
        };
        let handle = super::importer::open_regular(path).map_err(|e| match e {
            super::importer::ImportError::NotAFile { kind, .. } => {
                fail(format!("is {kind}, not a regular file"))
            }
            other => fail(format!("cannot read: {other}")),
        })?;
        let mut bytes = Vec::new();
        handle
            .take(Self::MAX_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| fail(format!("cannot read: {e}")))?;
        if bytes.len() as u64 > Self::MAX_BYTES {
            return Err(fail(format!(
                "larger than {} bytes: not a connection file",
                Self::MAX_BYTES
            )));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            ConnectionError {
                file: file.clone(),
                line,
                message: format!("not UTF-8 text (byte {at})"),
            }
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut spec = Self::parse(&text, base, &file)?;
        spec.path = Some(path.to_path_buf());
        Ok(spec)
    }

    /// Parses connection-file text.
    pub fn parse(text: &str, base: &Path, file: &str) -> Result<Self, ConnectionError> {
        let err = |line: usize, message: String| ConnectionError {
            file: file.to_string(),
            line,
            message,
        };
        let mut spec = SystemSpec {
            file: file.to_string(),
            path: None,
            fmus: Vec::new(),
            fmu_lines: Vec::new(),
            sets: Vec::new(),
            connections: Vec::new(),
            step: f64::NAN,
            start: 0.0,
            stop: f64::NAN,
            record: Vec::new(),
            stream: None,
        };
        let number = |line: usize, what: &str, v: &str| -> Result<f64, ConnectionError> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(line, format!("`{what}` needs a finite number, got `{v}`")))
        };
        // A byte-order mark (some Windows editors write one) is not a statement.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let (keyword, rest) = content
                .split_once(char::is_whitespace)
                .unwrap_or((content, ""));
            let rest = rest.trim();
            match keyword {
                "fmu" => {
                    let (name, p) = rest
                        .split_once(char::is_whitespace)
                        .ok_or_else(|| err(line, "expected `fmu NAME PATH`".into()))?;
                    // The name becomes a CSV column prefix and a telemetry unit: no dots (they
                    // separate instance and variable), no separators, nothing to escape.
                    if name.contains('.') {
                        return Err(err(
                            line,
                            format!("instance name `{name}` must not contain a dot"),
                        ));
                    }
                    if !name
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                    {
                        return Err(err(
                            line,
                            format!(
                                "instance name `{}` may hold only ASCII letters, digits, `_` and `-`",
                                name.escape_debug()
                            ),
                        ));
                    }
                    if spec.fmus.iter().any(|(n, _)| n == name) {
                        return Err(err(line, format!("instance `{name}` declared twice")));
                    }
                    spec.fmus.push((name.to_string(), base.join(p.trim())));
                    spec.fmu_lines.push(line);
                }
                "set" => {
                    let (lhs, value) = rest
                        .split_once('=')
                        .ok_or_else(|| err(line, "expected `set INSTANCE.VAR = VALUE`".into()))?;
                    let (inst, var) = split_var(lhs.trim()).ok_or_else(|| {
                        err(line, format!("`{}` is not INSTANCE.VARIABLE", lhs.trim()))
                    })?;
                    spec.sets.push((inst, var, value.trim().to_string(), line));
                }
                "connect" => {
                    let (a, b) = rest
                        .split_once("->")
                        .ok_or_else(|| err(line, "expected `connect A.OUT -> B.IN`".into()))?;
                    let (fi, fv) = split_var(a.trim()).ok_or_else(|| {
                        err(line, format!("`{}` is not INSTANCE.VARIABLE", a.trim()))
                    })?;
                    let (ti, tv) = split_var(b.trim()).ok_or_else(|| {
                        err(line, format!("`{}` is not INSTANCE.VARIABLE", b.trim()))
                    })?;
                    spec.connections.push(Connection {
                        from_instance: fi,
                        from_var: fv,
                        to_instance: ti,
                        to_var: tv,
                        line,
                    });
                }
                "step" => spec.step = number(line, "step", rest)?,
                "start" => spec.start = number(line, "start", rest)?,
                "stop" => spec.stop = number(line, "stop", rest)?,
                "record" => {
                    let (inst, var) = split_var(rest)
                        .ok_or_else(|| err(line, format!("`{rest}` is not INSTANCE.VARIABLE")))?;
                    spec.record.push((inst, var, line));
                }
                other => return Err(err(line, format!("unknown statement `{other}`"))),
            }
        }
        if spec.fmus.is_empty() {
            return Err(err(0, "no `fmu` statement".into()));
        }
        // NaN (not given) fails these comparisons too.
        if spec.step.is_nan() || spec.step <= 0.0 {
            return Err(err(0, "`step` must be given and positive".into()));
        }
        if spec.stop.is_nan() || spec.stop <= spec.start {
            return Err(err(0, "`stop` must be given and after `start`".into()));
        }
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_statements_and_names_bad_lines() {
        let text = "fmu a A.fmu\nfmu b sub/B.fmu # plant\nset b.strategy = external\nconnect a.out.x -> b.in.x\nstep 0.01\nstop 1\n";
        let s = SystemSpec::parse(text, Path::new("/x"), "sys.txt").unwrap();
        assert_eq!(s.fmus[1].1, Path::new("/x/sub/B.fmu"));
        assert_eq!(s.connections[0].from_var, "out.x");
        assert_eq!(s.sets[0].2, "external");
        for (bad, line) in [
            ("fmu a A.fmu\nfmu a B.fmu\nstep 1\nstop 2", 2),
            ("fmu a A.fmu\nconnect a.x b.y\n", 2),
            ("jump\n", 1),
        ] {
            let e = SystemSpec::parse(bad, Path::new("."), "f").unwrap_err();
            assert_eq!(e.line, line, "{bad}: {e}");
        }
        assert!(SystemSpec::parse("fmu a A.fmu\nstep 0\nstop 1", Path::new("."), "f").is_err());
        assert!(SystemSpec::parse("fmu a A.fmu\nstep 0.1\nstop nan", Path::new("."), "f").is_err());
    }
}
