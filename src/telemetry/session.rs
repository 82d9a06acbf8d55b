//! Zenoh sessions with safe defaults: a peer on loopback only, multicast and gossip scouting
//! off, endpoints only where a flag or a config file asks for them.
//!
//! Without flags, a recorder listens on `tcp/127.0.0.1:7447` and a publisher connects to it;
//! nothing listens on another interface. A Zenoh JSON5 config file (`--zenoh-config`) is the
//! base when given (real deployments, routers); `--listen` / `--connect` then replace its
//! endpoints. Scouting stays off unless the file switches it on.

use std::path::PathBuf;

use zenoh::Wait;

use super::TelemetryError;

/// The endpoint a recorder listens on and a publisher connects to by default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Who opens the session: decides the default endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Listens on [`DEFAULT_ENDPOINT`] by default.
    Recorder,
    /// Connects to [`DEFAULT_ENDPOINT`] by default.
    Publisher,
}

/// Whether an endpoint (`tcp/HOST:PORT`) listens on a loopback address only (127.0.0.0/8,
/// `[::1]`, `localhost`).
pub fn is_loopback_endpoint(endpoint: &str) -> bool {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let address = address.split('#').next().unwrap_or(address);
    let host = match address.rsplit_once(':') {
        Some((h, _)) => h,
        None => address,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Where a session listens and connects.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohOptions {
    /// A Zenoh JSON5 config file to start from.
    pub config_file: Option<PathBuf>,
    /// Endpoints to listen on (`tcp/127.0.0.1:7447`); replaces the default.
    pub listen: Vec<String>,
    /// Endpoints to connect to; replaces the default.
    pub connect: Vec<String>,
}

impl ZenohOptions {
    /// Connect to one endpoint, listen nowhere (what an FMU's `telemetry.endpoint` means).
    pub fn connect_to(endpoint: impl Into<String>) -> Self {
        Self {
            config_file: None,
            listen: Vec::new(),
            connect: vec![endpoint.into()],
        }
    }

    /// Listen on one endpoint, connect nowhere.
    pub fn listen_on(endpoint: impl Into<String>) -> Self {
        Self {
            config_file: None,
            listen: vec![endpoint.into()],
            connect: Vec::new(),
        }
    }

    /// The Zenoh configuration for `role`.
    pub fn config(&self, role: Role) -> Result<zenoh::Config, TelemetryError> {
        let zerr =
            |what: String| move |e: zenoh::Error| TelemetryError::Zenoh(format!("{what}: {e}"));
        let mut c = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(zerr(format!("zenoh config {}", path.display())))?,
            None => {
                let mut c = zenoh::Config::default();
                for (key, value) in [
                    ("mode", "\"peer\""),
                    ("scouting/multicast/enabled", "false"),
                    ("scouting/gossip/enabled", "false"),
                    // Publishers start before or after their recorder: a peer that cannot
                    // connect yet keeps retrying in the background (the default timeout -1).
                    ("connect/exit_on_failure", "false"),
                ] {
                    c.insert_json5(key, value)
                        .map_err(zerr(format!("setting {key}")))?;
                }
                c
            }
        };
        let explicit = !self.listen.is_empty() || !self.connect.is_empty();
        let (listen, connect) = if explicit {
            (self.listen.clone(), self.connect.clone())
        } else if self.config_file.is_some() {
            return Ok(c);
        } else {
            match role {
                Role::Recorder => (vec![DEFAULT_ENDPOINT.to_string()], Vec::new()),
                Role::Publisher => (Vec::new(), vec![DEFAULT_ENDPOINT.to_string()]),
            }
        };
        for e in listen.iter().chain(&connect) {
            e.parse::<zenoh::config::EndPoint>()
                .map_err(|err| TelemetryError::Endpoint {
                    endpoint: e.clone(),
                    reason: err.to_string(),
                })?;
        }
        for e in listen.iter().filter(|e| !is_loopback_endpoint(e)) {
            tracing::warn!(
                "listening on {e}: reachable from other machines, with no authentication or \
                 encryption in this build (TCP only); see docs/telemetry.md, \"Beyond this machine\""
            );
        }
        let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
        c.insert_json5("listen/endpoints", &json(&listen))
            .map_err(zerr("setting listen/endpoints".into()))?;
        c.insert_json5("connect/endpoints", &json(&connect))
            .map_err(zerr("setting connect/endpoints".into()))?;
        Ok(c)
    }
}

/// An open Zenoh session that several publishers (or a recorder) share; cheap to clone.
#[derive(Clone)]
pub struct TelemetrySession {
    pub(crate) session: zenoh::Session,
}

impl TelemetrySession {
    /// Opens a session for `role` with `options`.
    pub fn open(options: &ZenohOptions, role: Role) -> Result<Self, TelemetryError> {
        let config = options.config(role)?;
        let session = zenoh::open(config).wait().map_err(|e| {
            TelemetryError::Zenoh(format!(
                "opening a session (listen {:?}, connect {:?}): {e}",
                options.listen, options.connect
            ))
        })?;
        Ok(Self { session })
    }

    /// The Zenoh session itself (for declarations the telemetry API does not cover).
    pub fn zenoh(&self) -> &zenoh::Session {
        &self.session
    }

    /// Closes the session (publishers on it stop delivering).
    pub fn close(self) {
        if let Err(e) = self.session.close().wait() {
            tracing::warn!("closing the zenoh session: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn only_loopback_endpoints_count_as_loopback() {
        for e in [
            "tcp/127.0.0.1:7447",
            "tcp/127.8.0.1:1",
            "tcp/[::1]:7447",
            "tcp/localhost:7447",
        ] {
            assert!(super::is_loopback_endpoint(e), "{e}");
        }
        for e in [
            "tcp/0.0.0.0:7447",
            "tcp/[::]:7447",
            "tcp/10.0.0.3:7447",
            "tcp/example.org:1",
        ] {
            assert!(!super::is_loopback_endpoint(e), "{e}");
        }
    }

    use super::*;

    #[test]
    fn defaults_are_loopback_only_and_without_scouting() {
        let c = ZenohOptions::default().config(Role::Recorder).unwrap();
        let listen = c.get_json("listen/endpoints").unwrap();
        assert_eq!(listen, "[\"tcp/127.0.0.1:7447\"]");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
        let p = ZenohOptions::default().config(Role::Publisher).unwrap();
        assert_eq!(p.get_json("listen/endpoints").unwrap(), "[]");
    }

    #[test]
    fn a_bad_endpoint_is_named() {
        let o = ZenohOptions::connect_to("nonsense");
        let err = o.config(Role::Publisher).unwrap_err().to_string();
        assert!(err.contains("nonsense"), "{err}");
    }
}
