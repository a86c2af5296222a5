//! Node configuration: JSON5 files, with the zenoh session settings every node shares.

use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::secure::{access_control, Tls};

/// Why a configuration could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Parse { path: PathBuf, source: json5::Error },
    #[error("zenoh configuration {path}: {source}")]
    ZenohFile { path: PathBuf, source: zenoh::Error },
    #[error("zenoh configuration: {0}")]
    Zenoh(#[source] zenoh::Error),
    #[error(transparent)]
    Secure(#[from] crate::secure::SecureError),
}

/// The zenoh session of a node. The defaults are the all-in-sim setup: peer mode, multicast
/// scouting off, no router; each node listens on its own endpoint and connects to the others.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetConfig {
    /// The robot name: keys are `footfall/<robot>/...`.
    pub robot: String,
    /// `peer` or `client`.
    pub mode: String,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Multicast scouting (off by default: loopback setups need none).
    pub multicast: bool,
    /// A full zenoh configuration file (JSON5) to start from; `listen`/`connect`/`mode` above
    /// override its fields when non-empty.
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS with the certificates of a `footfall certs` folder, and the access control of
    /// the role ([`crate::secure`]), applied over `zenoh_config`.
    pub tls: Option<Tls>,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            robot: "sim".into(),
            mode: "peer".into(),
            listen: Vec::new(),
            connect: Vec::new(),
            multicast: false,
            zenoh_config: None,
            tls: None,
        }
    }
}

impl NetConfig {
    /// Loopback peer on `port`, connecting to the peers on `peers`.
    pub fn loopback(robot: &str, port: u16, peers: &[u16]) -> NetConfig {
        NetConfig {
            robot: robot.into(),
            listen: vec![format!("tcp/127.0.0.1:{port}")],
            connect: peers.iter().map(|p| format!("tcp/127.0.0.1:{p}")).collect(),
            ..NetConfig::default()
        }
    }

    /// Endpoints given on a command line replace the configured ones.
    pub fn override_endpoints(&mut self, listen: Vec<String>, connect: Vec<String>) {
        if !listen.is_empty() {
            self.listen = listen;
        }
        if !connect.is_empty() {
            self.connect = connect;
        }
    }

    /// The zenoh configuration this describes.
    pub fn zenoh(&self) -> Result<zenoh::Config, ConfigError> {
        let mut c = match &self.zenoh_config {
            Some(p) => zenoh::Config::from_file(p).map_err(|source| ConfigError::ZenohFile {
                path: p.clone(),
                source,
            })?,
            None => zenoh::Config::default(),
        };
        let z = ConfigError::Zenoh;
        let json = |v: &[String]| serde_json_list(v);
        c.insert_json5("mode", &format!("\"{}\"", self.mode))
            .map_err(z)?;
        c.insert_json5("scouting/multicast/enabled", &self.multicast.to_string())
            .map_err(z)?;
        if !self.listen.is_empty() {
            c.insert_json5("listen/endpoints", &json(&self.listen))
                .map_err(z)?;
        }
        if !self.connect.is_empty() {
            c.insert_json5("connect/endpoints", &json(&self.connect))
                .map_err(z)?;
        }
        if let Some(tls) = &self.tls {
            let names = tls.names()?;
            c.insert_json5("transport/link/tls", &tls.transport().to_string())
                .map_err(z)?;
            let acl = access_control(tls.role, &self.robot, names.of(tls.role.peer()));
            c.insert_json5("access_control", &acl.to_string())
                .map_err(z)?;
            // no connections but the configured ones: a locator learned by gossip could be a
            // plain-TCP one on this machine, which the access control trusts
            c.insert_json5("scouting/gossip/enabled", "false")
                .map_err(z)?;
        }
        Ok(c)
    }
}

fn serde_json_list(v: &[String]) -> String {
    let items: Vec<String> = v.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", items.join(","))
}

/// Load a JSON5 configuration file; unknown keys are errors when `T` denies them.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })?;
    json5::from_str(&text).map_err(|source| ConfigError::Parse {
        path: path.to_owned(),
        source,
    })
}
