//! The laptop + robot deployment's zenoh security: mutual TLS with the certificates `footfall
//! certs` makes, and access control generated per role (never hand-written). The facts about
//! zenoh 1.10's `access_control` it relies on are in `../shared/zenoh-acl.md`.
//!
//! A certificate folder holds `ca.pem`, and per role `<role>.pem` and `<role>-key.pem`, and
//! `names.json` with the certificates' common names (`{"robot": "...", "laptop": "..."}`), which
//! the access control keys on.
//!
//! What each side lets through, the peer across the TLS link identified by its certificate's
//! common name (default deny; the listener learns it with mTLS):
//! - the robot takes from the laptop only puts on `plan`, `planner/status`, `terrain/*` and
//!   `config/**` (perception's topics from whichever side runs it), and sends it only
//!   `robot/**`, `sensor/**`, `sim/**`, `terrain/*` and `config/**`;
//! - the laptop mirrors that: it takes `robot/**`, `sensor/**`, `sim/**`, `terrain/*`,
//!   `config/**` from the robot and sends it `plan`, `planner/status`, `terrain/*`, `config/**`;
//! - declarations (subscribers, liveliness tokens and their subscribers and queries) pass both
//!   ways on `footfall/<robot>/**`, so either side may subscribe to anything the other may put;
//! - the processes on the same machine (plain TCP or a Unix socket over the loopback interface:
//!   the recorder, perception beside the planner) may do anything.
//!
//! A peer with a certificate of the wrong role matches no policy: nothing it puts arrives, and
//! nothing is sent to it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// Which side of the deployment a node is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The robot: the controller (bridge or simulated robot), perhaps perception.
    Robot,
    /// The laptop: the planner, perhaps perception.
    Laptop,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Robot => "robot",
            Role::Laptop => "laptop",
        }
    }

    /// The other side.
    pub fn peer(self) -> Role {
        match self {
            Role::Robot => Role::Laptop,
            Role::Laptop => Role::Robot,
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A node's TLS setup: the certificate folder and the role whose certificate it presents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tls {
    pub dir: PathBuf,
    pub role: Role,
}

/// The common names of the two roles' certificates (`names.json` of a certificate folder).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Names {
    pub robot: String,
    pub laptop: String,
}

impl Names {
    pub fn of(&self, role: Role) -> &str {
        match role {
            Role::Robot => &self.robot,
            Role::Laptop => &self.laptop,
        }
    }
}

/// The file names in a certificate folder.
pub const CA_FILE: &str = "ca.pem";
pub const NAMES_FILE: &str = "names.json";

/// `<role>.pem` and `<role>-key.pem`.
pub fn cert_files(dir: &Path, role: Role) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{role}.pem")),
        dir.join(format!("{role}-key.pem")),
    )
}

/// What is wrong with a certificate folder.
#[derive(Debug, thiserror::Error)]
pub enum SecureError {
    #[error("certificate folder {dir}: {file} is missing (make the folder with `footfall certs --out {dir}`)")]
    Missing { dir: PathBuf, file: String },
    #[error("{path}: {message}")]
    Names { path: PathBuf, message: String },
}

impl Tls {
    /// The common names, read from the folder's `names.json`, after checking that the files
    /// this role needs are there.
    pub fn names(&self) -> Result<Names, SecureError> {
        let (cert, key) = cert_files(&self.dir, self.role);
        for f in [self.dir.join(CA_FILE), cert, key, self.dir.join(NAMES_FILE)] {
            if !f.is_file() {
                return Err(SecureError::Missing {
                    dir: self.dir.clone(),
                    file: f
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                });
            }
        }
        let path = self.dir.join(NAMES_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| SecureError::Names {
            path: path.clone(),
            message: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| SecureError::Names {
            path,
            message: e.to_string(),
        })
    }

    /// The `transport/link/tls` section: this role's certificate and key for both listening
    /// and connecting, the folder's CA as the only root, and mutual TLS.
    pub fn transport(&self) -> Value {
        let (cert, key) = cert_files(&self.dir, self.role);
        let s = |p: PathBuf| p.to_string_lossy().into_owned();
        json!({
            "root_ca_certificate": s(self.dir.join(CA_FILE)),
            "listen_certificate": s(cert.clone()),
            "listen_private_key": s(key.clone()),
            "connect_certificate": s(cert),
            "connect_private_key": s(key),
            "enable_mtls": true,
        })
    }
}

/// The `access_control` section for a node of `role` on robot `robot`, the other side's
/// certificate named `peer_cn` (see the module docs).
pub fn access_control(role: Role, robot: &str, peer_cn: &str) -> Value {
    let keys = |suffixes: &[&str]| -> Vec<String> {
        suffixes
            .iter()
            .map(|s| format!("footfall/{robot}/{s}"))
            .collect()
    };
    let planner = ["plan", "planner/status", "terrain/*", "config/**"];
    let robot_side = ["robot/**", "sensor/**", "sim/**", "terrain/*", "config/**"];
    let (takes, sends) = match role {
        Role::Robot => (&planner[..], &robot_side[..]),
        Role::Laptop => (&robot_side[..], &planner[..]),
    };
    let peer = role.peer();
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": [
            { "id": format!("puts-from-the-{peer}"), "permission": "allow", "flows": ["ingress"],
              "messages": ["put"], "key_exprs": keys(takes) },
            { "id": format!("puts-to-the-{peer}"), "permission": "allow", "flows": ["egress"],
              "messages": ["put"], "key_exprs": keys(sends) },
            { "id": "declarations", "permission": "allow", "flows": ["ingress", "egress"],
              "messages": ["declare_subscriber", "liveliness_token",
                           "declare_liveliness_subscriber", "liveliness_query"],
              "key_exprs": keys(&["**"]) },
            { "id": "anything", "permission": "allow", "flows": ["ingress", "egress"],
              "messages": ["put", "delete", "declare_subscriber", "query", "reply",
                           "declare_queryable", "liveliness_token", "liveliness_query",
                           "declare_liveliness_subscriber"],
              "key_exprs": ["**"] },
        ],
        "subjects": [
            { "id": peer.name(), "cert_common_names": [peer_cn] },
            { "id": "this-machine", "interfaces": ["lo"], "link_protocols": ["tcp", "unixsock-stream"] },
        ],
        "policies": [
            { "id": format!("the-{peer}"), "subjects": [peer.name()],
              "rules": [format!("puts-from-the-{peer}"), format!("puts-to-the-{peer}"), "declarations"] },
            { "id": "this-machine", "subjects": ["this-machine"], "rules": ["anything"] },
        ],
    })
}
