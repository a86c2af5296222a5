//! `footfall certs`: a small certificate authority and one certificate + key per role (robot,
//! laptop) for the deployment's mutual TLS, with the common names its access control keys on
//! ([`footfall_msgs::secure`]); and `footfall config show`, the effective zenoh configuration of
//! each role.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use footfall_msgs::config::NetConfig;
use footfall_msgs::secure::{cert_files, Names, Role, Tls, CA_FILE, NAMES_FILE};
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair,
    KeyUsagePurpose,
};

/// Make the certificates of a laptop + robot deployment.
#[derive(Debug, Args)]
#[command(
    long_about = "Make a small certificate authority and one certificate and key per role \
(robot, laptop) for footfall's mutual TLS, in DIR: ca.pem (and ca-key.pem, to sign more later), \
robot.pem + robot-key.pem, laptop.pem + laptop-key.pem, and names.json with the common names the \
access control keys on. Keys are written with permissions 0600. Copy ca.pem, names.json and the \
robot's pair to the robot, ca.pem, names.json and the laptop's pair to the laptop; keep ca-key.pem \
off both.\n\nExample: footfall certs --out certs --robot-host biped.local --robot-host 192.168.1.20"
)]
pub struct CertsArgs {
    /// The folder to write (created if absent).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The robot certificate's common name.
    #[arg(long, default_value = "footfall-robot")]
    pub robot_name: String,
    /// The laptop certificate's common name.
    #[arg(long, default_value = "footfall-laptop")]
    pub laptop_name: String,
    /// A host name or IP address the laptop reaches the robot by (the robot certificate's
    /// subject alternative names; repeat). localhost and 127.0.0.1 are always in.
    #[arg(long, value_name = "HOST")]
    pub robot_host: Vec<String>,
    /// Replace certificates already in DIR.
    #[arg(long)]
    pub force: bool,
    /// Certificates valid for this many days.
    #[arg(long, default_value_t = 825)]
    pub days: u32,
}

/// What [`make`] wrote.
#[derive(Debug)]
pub struct Made {
    pub files: Vec<PathBuf>,
    pub names: Names,
}

/// The files of a certificate folder, in the order they are written.
fn files(dir: &Path) -> Vec<PathBuf> {
    let (rc, rk) = cert_files(dir, Role::Robot);
    let (lc, lk) = cert_files(dir, Role::Laptop);
    vec![
        dir.join(CA_FILE),
        dir.join("ca-key.pem"),
        rc,
        rk,
        lc,
        lk,
        dir.join(NAMES_FILE),
    ]
}

fn check_name(what: &str, name: &str) -> Result<()> {
    if name.is_empty() || name.len() > 64 || !name.chars().all(|c| c.is_ascii_graphic()) {
        bail!("{what} {name:?}: a common name is 1-64 printable ASCII characters without spaces");
    }
    Ok(())
}

/// Make the CA and both roles' certificates in `args.out`.
pub fn make(args: &CertsArgs) -> Result<Made> {
    check_name("--robot-name", &args.robot_name)?;
    check_name("--laptop-name", &args.laptop_name)?;
    if args.robot_name == args.laptop_name {
        bail!(
            "the robot and the laptop need different common names (both {:?}): the access control tells them apart by it",
            args.robot_name
        );
    }
    if args.days == 0 {
        bail!("--days must be at least 1");
    }
    let dir = &args.out;
    let files = files(dir);
    if !args.force {
        let there: Vec<String> = files
            .iter()
            .filter(|f| f.exists())
            .map(|f| f.display().to_string())
            .collect();
        if !there.is_empty() {
            bail!(
                "{} already holds {}: not overwritten (--force replaces them, and every peer then needs the new ones)",
                dir.display(),
                there.join(", ")
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;

    let validity = |p: &mut CertificateParams| {
        let start = time::OffsetDateTime::now_utc() - time::Duration::hours(1);
        p.not_before = start;
        p.not_after = start + time::Duration::days(args.days.into());
    };

    let ca_key = KeyPair::generate().context("making the CA's key")?;
    let mut ca = CertificateParams::default();
    ca.distinguished_name
        .push(DnType::CommonName, "footfall deployment CA");
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut ca);
    let ca_cert = ca.self_signed(&ca_key).context("signing the CA")?;

    let leaf = |cn: &str, hosts: Vec<String>| -> Result<(String, String)> {
        let key = KeyPair::generate().context("making a key")?;
        let mut p = CertificateParams::new(hosts).context("subject alternative names")?;
        p.distinguished_name.push(DnType::CommonName, cn);
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        validity(&mut p);
        let cert = p
            .signed_by(&key, &ca_cert, &ca_key)
            .with_context(|| format!("signing {cn}'s certificate"))?;
        Ok((cert.pem(), key.serialize_pem()))
    };
    let mut robot_hosts = vec!["localhost".to_string(), "127.0.0.1".to_string()];
    for h in &args.robot_host {
        if !robot_hosts.contains(h) {
            robot_hosts.push(h.clone());
        }
    }
    let (robot_pem, robot_key) = leaf(&args.robot_name, robot_hosts)?;
    let (laptop_pem, laptop_key) = leaf(
        &args.laptop_name,
        vec!["localhost".into(), "127.0.0.1".into()],
    )?;
    let names = Names {
        robot: args.robot_name.clone(),
        laptop: args.laptop_name.clone(),
    };
    let contents = [
        (ca_cert.pem(), false),
        (ca_key.serialize_pem(), true),
        (robot_pem, false),
        (robot_key, true),
        (laptop_pem, false),
        (laptop_key, true),
        (serde_json::to_string_pretty(&names)? + "\n", false),
    ];
    for (path, (text, secret)) in files.iter().zip(contents) {
        write(path, text.as_bytes(), secret)?;
    }
    Ok(Made { files, names })
}

/// Writes `bytes` to `path`, readable by its owner only if `secret` (0600 from the start: the
/// key is never readable by others, not even for a moment).
fn write(path: &Path, bytes: &[u8], secret: bool) -> Result<()> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create(true).truncate(true);
    #[cfg(unix)]
    let mode = if secret { 0o600 } else { 0o644 };
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut o, mode);
    #[cfg(not(unix))]
    let _ = secret;
    let mut f = o
        .open(path)
        .with_context(|| format!("writing {}", path.display()))?;
    // an existing file keeps its mode through open(): set it
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        f.set_permissions(std::fs::Permissions::from_mode(mode))
            .with_context(|| format!("setting the permissions of {}", path.display()))?;
    }
    f.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))
}

/// `footfall certs`: make them and say what was made.
pub fn run(args: CertsArgs) -> Result<()> {
    let made = make(&args)?;
    for f in &made.files {
        println!("wrote {}", f.display());
    }
    println!(
        "robot certificate: CN {} (hosts: localhost, 127.0.0.1{}); laptop certificate: CN {}",
        made.names.robot,
        args.robot_host
            .iter()
            .map(|h| format!(", {h}"))
            .collect::<String>(),
        made.names.laptop
    );
    println!(
        "copy ca.pem, names.json, robot.pem and robot-key.pem to the robot; ca.pem, names.json, laptop.pem and laptop-key.pem to the laptop; keep ca-key.pem on neither"
    );
    Ok(())
}

/// Print the effective zenoh configuration of a role.
#[derive(Debug, Args)]
#[command(
    long_about = "Print the zenoh configuration a node of ROLE runs with over the certificates \
in DIR: mutual TLS with the role's certificate and the access control generated for the role \
(what the other side may put and receive), as JSON.\n\nExample: footfall config show --role robot \
--tls certs --listen tls/0.0.0.0:7447"
)]
pub struct ConfigShowArgs {
    /// The side whose configuration to print.
    #[arg(long, value_enum)]
    pub role: RoleArg,
    /// The certificate folder (`footfall certs --out DIR`).
    #[arg(long, value_name = "DIR")]
    pub tls: PathBuf,
    /// Robot name: keys are footfall/<robot>/...
    #[arg(long, default_value = "sim")]
    pub robot: String,
    /// Endpoints to listen on.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RoleArg {
    Robot,
    Laptop,
}

impl From<RoleArg> for Role {
    fn from(r: RoleArg) -> Role {
        match r {
            RoleArg::Robot => Role::Robot,
            RoleArg::Laptop => Role::Laptop,
        }
    }
}

/// The [`NetConfig`] of a secure node of `role`.
pub fn secure_net(role: Role, dir: &Path, robot: &str) -> NetConfig {
    NetConfig {
        robot: robot.into(),
        tls: Some(Tls {
            dir: dir.to_owned(),
            role,
        }),
        ..NetConfig::default()
    }
}

/// The effective zenoh configuration, as JSON text.
pub fn show(args: &ConfigShowArgs) -> Result<String> {
    let mut net = secure_net(args.role.into(), &args.tls, &args.robot);
    net.override_endpoints(args.listen.clone(), args.connect.clone());
    let config = net.zenoh()?;
    Ok(format!("{config}"))
}

/// `footfall config ...`.
#[derive(Debug, clap::Subcommand)]
pub enum ConfigCmd {
    /// Print the effective zenoh configuration of a role (mutual TLS and access control).
    Show(ConfigShowArgs),
}

/// Run a `footfall config` command.
pub fn run_config(cmd: ConfigCmd) -> Result<()> {
    match cmd {
        ConfigCmd::Show(a) => {
            println!("{}", show(&a)?);
            Ok(())
        }
    }
}
