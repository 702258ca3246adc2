//! Who may reach a bridge (docs/hosts.md, "Security" and "Threat model"):
//! TLS on `tls/` endpoints, zenoh's user/password authentication, zenoh's
//! access control limited to the bridge's own keys, and the refusal of an
//! unauthenticated endpoint that is not loopback.
//!
//! Everything here is zenoh's own mechanism, configured: `transport.link.tls`
//! (certificates, mutual TLS), `transport.auth.usrpwd` (user, password,
//! dictionary file) and `access_control` (rules per key expression and
//! flow). The bridge adds only the checks before zenoh starts.
//!
//! # Examples
//!
//! ```
//! use sge_bridge::security::{Role, Security};
//!
//! // Loopback needs nothing, as before.
//! let open = Security::default();
//! assert!(open.check_endpoint(Role::Listen, "tcp/127.0.0.1:7447").is_ok());
//! // A listener on every interface without authentication is refused …
//! let err = open.check_endpoint(Role::Listen, "tcp/0.0.0.0:7447").unwrap_err();
//! assert!(err.is_usage(), "{err}");
//! // … unless the user says --insecure (a warning, not an error).
//! let insecure = Security { insecure: true, ..Security::default() };
//! let warnings = insecure.check_endpoint(Role::Listen, "tcp/0.0.0.0:7447").unwrap();
//! assert!(warnings[0].contains("--insecure"), "{warnings:?}");
//! ```

use std::net::IpAddr;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::BridgeError;

/// The security options of `sge bridge`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SecurityArgs {
    /// TLS: this bridge's certificate (PEM): a listener's on tls/ endpoints, and the client certificate with --tls-client-auth.
    #[arg(long, value_name = "PEM")]
    pub tls_cert: Option<PathBuf>,
    /// TLS: the private key of --tls-cert (PEM).
    #[arg(long, value_name = "PEM")]
    pub tls_key: Option<PathBuf>,
    /// TLS: the certificate authority (PEM) the peers' certificates must be signed by (the listener's, and with --tls-client-auth the connecting bridges').
    #[arg(long, value_name = "PEM")]
    pub tls_ca: Option<PathBuf>,
    /// Mutual TLS: a listener accepts only peers with a certificate signed by --tls-ca; a connecting bridge presents --tls-cert.
    #[arg(long)]
    pub tls_client_auth: bool,
    /// User/password authentication: the user this bridge connects as (with --password-file).
    #[arg(long)]
    pub user: Option<String>,
    /// The file whose first line is --user's password (never a password on the command line).
    #[arg(long, value_name = "FILE")]
    pub password_file: Option<PathBuf>,
    /// A listener's users: one `user:password` a line; a connecting bridge must log in as one of them.
    #[arg(long, value_name = "FILE")]
    pub credentials_file: Option<PathBuf>,
    /// Allow a non-loopback endpoint (or --scout) without authentication (prints a warning).
    #[arg(long)]
    pub insecure: bool,
}

/// A password, never printed (`Debug` shows `***`).
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(String);

impl Secret {
    /// The password itself (for zenoh's config only).
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("***")
    }
}

impl From<&str> for Secret {
    fn from(s: &str) -> Self {
        Self(s.to_string())
    }
}

/// TLS files (`--tls-*`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tls {
    /// This bridge's certificate.
    pub cert: Option<PathBuf>,
    /// Its private key.
    pub key: Option<PathBuf>,
    /// The authority the peers' certificates are checked against.
    pub ca: Option<PathBuf>,
    /// Mutual TLS.
    pub client_auth: bool,
}

/// The security of one bridge, checked ([`Security::from_args`]): what
/// [`crate::Bridge::start`] gives zenoh. `Security::default()` is a bridge
/// with none, allowed on loopback only.
#[derive(Debug, Clone, Default)]
pub struct Security {
    /// TLS files, if any was given.
    pub tls: Option<Tls>,
    /// The user and password this bridge connects with.
    pub login: Option<(String, Secret)>,
    /// A listener's `user:password` dictionary.
    pub credentials_file: Option<PathBuf>,
    /// `--insecure`.
    pub insecure: bool,
}

/// Which way an endpoint is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `--listen`.
    Listen,
    /// `--connect`.
    Connect,
}

impl Role {
    fn verb(self) -> &'static str {
        match self {
            Role::Listen => "listen on",
            Role::Connect => "connect to",
        }
    }
}

/// What the summary says of a bridge's security.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct SecuritySummary {
    /// TLS files were given (`tls/` endpoints possible).
    pub tls: bool,
    /// Mutual TLS.
    pub mutual_tls: bool,
    /// This bridge logs in with a user and password.
    pub login: bool,
    /// This bridge asks connecting peers for a user and password.
    pub credentials: bool,
    /// `--insecure` was given.
    pub insecure: bool,
}

fn insecure(what: String) -> BridgeError {
    BridgeError::Insecure(what)
}

fn io(path: &Path, source: std::io::Error) -> BridgeError {
    BridgeError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// A warning if `path` can be read by other users than its owner.
fn loose_permissions(path: &Path, what: &str) -> Option<String> {
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(path).ok()?.permissions().mode();
    (mode & 0o077 != 0).then(|| {
        format!(
            "{what} {} can be read by other users (mode {:o}): chmod 600 it",
            path.display(),
            mode & 0o777
        )
    })
}

/// The password: the first line of `path`, without its line end.
fn read_password(path: &Path) -> Result<Secret, BridgeError> {
    let text = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    let line = text.lines().next().unwrap_or("").trim_end_matches('\r');
    if line.is_empty() {
        return Err(insecure(format!(
            "--password-file {}: its first line is empty (it holds the password)",
            path.display()
        )));
    }
    Ok(Secret(line.to_string()))
}

/// Checks a `user:password` dictionary the way zenoh reads it (one entry a
/// line, user and password not empty); the error names the line, never
/// its text.
fn check_credentials(path: &Path) -> Result<usize, BridgeError> {
    let text = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    let mut users = 0;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        match line.split_once(':') {
            Some((u, p)) if !u.trim().is_empty() && !p.trim().is_empty() => users += 1,
            _ => {
                return Err(insecure(format!(
                    "--credentials-file {} line {}: expected user:password",
                    path.display(),
                    n + 1
                )))
            }
        }
    }
    if users == 0 {
        return Err(insecure(format!(
            "--credentials-file {}: no user:password line",
            path.display()
        )));
    }
    Ok(users)
}

fn utf8(path: &Path) -> Result<&str, BridgeError> {
    path.to_str()
        .ok_or_else(|| insecure(format!("{}: not a UTF-8 path", path.display())))
}

impl Security {
    /// Checks the options and reads the password file. Returns the
    /// security and its warnings (files other users can read).
    ///
    /// # Errors
    /// [`BridgeError::Insecure`] for an inconsistent set (`--user`
    /// without `--password-file`, a key without its certificate, mutual TLS
    /// without an authority, a malformed dictionary); [`BridgeError::Io`]
    /// for a file that cannot be read.
    pub fn from_args(a: &SecurityArgs) -> Result<(Self, Vec<String>), BridgeError> {
        let mut warnings = Vec::new();
        let login = match (&a.user, &a.password_file) {
            (Some(u), Some(p)) => {
                if u.is_empty() || u.contains(':') {
                    return Err(insecure(format!(
                        "--user {u:?}: a user name is not empty and has no ':'"
                    )));
                }
                warnings.extend(loose_permissions(p, "--password-file"));
                Some((u.clone(), read_password(p)?))
            }
            (None, None) => None,
            (Some(_), None) => {
                return Err(insecure(
                    "--user needs --password-file FILE (the password's file: never a password \
                     on the command line)"
                        .into(),
                ))
            }
            (None, Some(_)) => return Err(insecure("--password-file needs --user".into())),
        };
        if let Some(p) = &a.credentials_file {
            warnings.extend(loose_permissions(p, "--credentials-file"));
            check_credentials(p)?;
        }
        let any_tls =
            a.tls_cert.is_some() || a.tls_key.is_some() || a.tls_ca.is_some() || a.tls_client_auth;
        let tls = any_tls.then(|| Tls {
            cert: a.tls_cert.clone(),
            key: a.tls_key.clone(),
            ca: a.tls_ca.clone(),
            client_auth: a.tls_client_auth,
        });
        if let Some(t) = &tls {
            if t.cert.is_some() != t.key.is_some() {
                return Err(insecure(
                    "--tls-cert and --tls-key go together (a certificate and its private key)"
                        .into(),
                ));
            }
            if t.client_auth && (t.ca.is_none() || t.cert.is_none()) {
                return Err(insecure(
                    "--tls-client-auth needs --tls-ca (to check the peers' certificates) and \
                     --tls-cert/--tls-key (this bridge's own)"
                        .into(),
                ));
            }
            for p in [&t.cert, &t.key, &t.ca].into_iter().flatten() {
                std::fs::metadata(p).map_err(|e| io(p, e))?;
            }
            if let Some(k) = &t.key {
                warnings.extend(loose_permissions(k, "--tls-key"));
            }
        }
        let security = Self {
            tls,
            login,
            credentials_file: a.credentials_file.clone(),
            insecure: a.insecure,
        };
        Ok((security, warnings))
    }

    fn mutual_tls(&self) -> bool {
        self.tls.as_ref().is_some_and(|t| t.client_auth)
    }

    /// What the summary says.
    pub fn summary(&self) -> SecuritySummary {
        SecuritySummary {
            tls: self.tls.is_some(),
            mutual_tls: self.mutual_tls(),
            login: self.login.is_some(),
            credentials: self.credentials_file.is_some(),
            insecure: self.insecure,
        }
    }

    /// Whether a peer on this endpoint proves who it is: user/password
    /// (`--credentials-file` for a listener, `--user` for a connector), or
    /// mutual TLS on a `tls/` endpoint.
    fn authenticated(&self, role: Role, proto: &str) -> bool {
        let usrpwd = match role {
            Role::Listen => self.credentials_file.is_some(),
            Role::Connect => self.login.is_some(),
        };
        usrpwd || (proto == "tls" && self.mutual_tls())
    }

    /// Checks one endpoint. A non-loopback one without authentication is
    /// refused (or, with `--insecure`, a warning); a `tls/` one needs its
    /// files. Returns the warnings.
    ///
    /// # Errors
    /// [`BridgeError::Insecure`]: the reason and what to give instead.
    pub fn check_endpoint(&self, role: Role, endpoint: &str) -> Result<Vec<String>, BridgeError> {
        let (proto, host) = split_endpoint(endpoint)?;
        let tls = self.tls.clone().unwrap_or_default();
        if proto == "tls" {
            let missing = match role {
                Role::Listen if tls.cert.is_none() => Some("--tls-cert and --tls-key"),
                Role::Connect if tls.ca.is_none() => {
                    Some("--tls-ca (the authority that signed the listener's certificate)")
                }
                _ => None,
            };
            if let Some(m) = missing {
                return Err(insecure(format!("{} {endpoint} needs {m}", role.verb())));
            }
        }
        let mut warnings = Vec::new();
        if is_loopback(host) {
            return Ok(warnings);
        }
        if proto == "tcp" && self.tls.is_some() {
            let fix = format!("tls/{}", &endpoint[4..]);
            let what =
                format!("--tls-* given, but {endpoint} is plain TCP (in clear on the network)");
            if !self.insecure {
                return Err(insecure(format!(
                    "{what}: use {fix}, or --insecure to allow it"
                )));
            }
            warnings.push(format!("--insecure: {what}"));
        }
        if !self.authenticated(role, proto) {
            let how = match role {
                Role::Listen => {
                    "--credentials-file FILE (the users who may connect), or a tls/ endpoint with \
                     --tls-cert, --tls-key, --tls-ca and --tls-client-auth (mutual TLS)"
                }
                Role::Connect => {
                    "--user NAME --password-file FILE, or a tls/ endpoint with --tls-cert, \
                     --tls-key, --tls-ca and --tls-client-auth (mutual TLS)"
                }
            };
            let risk = format!(
                "anyone who can reach {endpoint} could read every exported topic and publish \
                 into every imported one"
            );
            if !self.insecure {
                return Err(insecure(format!(
                    "refusing to {} {endpoint} without authentication: {risk}. Give {how}; or \
                     --insecure on a network you trust",
                    role.verb()
                )));
            }
            warnings.push(format!(
                "--insecure: {endpoint} is not loopback and not authenticated: {risk}"
            ));
        } else if proto == "tcp" {
            warnings.push(format!(
                "{endpoint}: the user/password authenticate the connecting bridge, but the \
                 samples cross in clear and the listener is not authenticated to it: use tls/ \
                 with --tls-ca"
            ));
        }
        Ok(warnings)
    }

    /// Checks every endpoint and `--scout` (multicast scouting finds and
    /// joins peers on the network: it needs authentication like a
    /// non-loopback endpoint). Returns the warnings.
    ///
    /// # Errors
    /// [`BridgeError::Insecure`] for the first endpoint refused.
    pub fn check(
        &self,
        listen: &[String],
        connect: &[String],
        scout: bool,
    ) -> Result<Vec<String>, BridgeError> {
        let mut warnings = Vec::new();
        for (role, list) in [(Role::Listen, listen), (Role::Connect, connect)] {
            for e in list {
                warnings.extend(self.check_endpoint(role, e)?);
            }
        }
        let any_auth = self.login.is_some() || self.credentials_file.is_some() || self.mutual_tls();
        if scout && !any_auth {
            if !self.insecure {
                return Err(insecure(
                    "refusing --scout without authentication: multicast scouting joins any \
                     zenoh peer on the network. Give --credentials-file and --user/--password-file, \
                     or mutual TLS; or --insecure on a network you trust"
                        .into(),
                ));
            }
            warnings.push("--insecure: --scout joins any zenoh peer on the network".into());
        }
        Ok(warnings)
    }

    /// Puts the TLS and user/password settings into zenoh's config.
    ///
    /// # Errors
    /// [`BridgeError::Zenoh`] if zenoh refuses a value,
    /// [`BridgeError::Insecure`] for a path that is not UTF-8.
    pub fn apply(&self, c: &mut zenoh::Config) -> Result<(), BridgeError> {
        let set = |c: &mut zenoh::Config, k: &str, v: serde_json::Value| {
            c.insert_json5(k, &v.to_string())
                .map_err(|e| BridgeError::Zenoh(format!("config {k}: {e}")))
        };
        if let Some(t) = &self.tls {
            let tls = "transport/link/tls";
            if let Some(ca) = &t.ca {
                set(c, &format!("{tls}/root_ca_certificate"), utf8(ca)?.into())?;
            }
            if let (Some(cert), Some(key)) = (&t.cert, &t.key) {
                set(c, &format!("{tls}/listen_certificate"), utf8(cert)?.into())?;
                set(c, &format!("{tls}/listen_private_key"), utf8(key)?.into())?;
                if t.client_auth {
                    set(c, &format!("{tls}/connect_certificate"), utf8(cert)?.into())?;
                    set(c, &format!("{tls}/connect_private_key"), utf8(key)?.into())?;
                }
            }
            set(c, &format!("{tls}/enable_mtls"), t.client_auth.into())?;
            set(c, &format!("{tls}/verify_name_on_connect"), true.into())?;
        }
        if self.login.is_some() || self.credentials_file.is_some() {
            // One object: zenoh wants user and password together.
            let mut usrpwd = serde_json::Map::new();
            if let Some((u, p)) = &self.login {
                usrpwd.insert("user".into(), u.as_str().into());
                usrpwd.insert("password".into(), p.expose().into());
            }
            if let Some(d) = &self.credentials_file {
                usrpwd.insert("dictionary_file".into(), utf8(d)?.into());
            }
            set(c, "transport/auth/usrpwd", usrpwd.into())?;
        }
        Ok(())
    }
}

/// zenoh's access control for a bridge: deny everything but, per peer,
/// puts in on the import keys and out on the export keys, and the
/// subscriptions that route them (ours out on the import keys, the peers'
/// in on the export keys), and zenoh's own liveliness subscriptions on
/// those keys (no token is declared there). A peer cannot publish into a
/// key we did not import (nor a wildcard over it), subscribe to one we do
/// not export, query, or declare queryables or liveliness tokens.
pub fn access_control(imports: &[String], exports: &[String]) -> serde_json::Value {
    let mut rules = Vec::new();
    let mut ids = Vec::new();
    for (id, keys, message, flow) in [
        ("import-put", imports, "put", "ingress"),
        ("import-subscribe", imports, "declare_subscriber", "egress"),
        ("export-put", exports, "put", "egress"),
        ("export-subscribe", exports, "declare_subscriber", "ingress"),
    ] {
        if keys.is_empty() {
            continue;
        }
        rules.push(serde_json::json!({
            "id": id,
            "key_exprs": keys,
            "messages": [message],
            "flows": [flow],
            "permission": "allow",
        }));
        ids.push(id);
    }
    // zenoh declares liveliness subscribers on a publisher's and a
    // subscriber's keys itself (matching); no liveliness token is ever
    // declared on them, so they tell a peer nothing.
    let all: Vec<&String> = imports.iter().chain(exports).collect();
    if !all.is_empty() {
        rules.push(serde_json::json!({
            "id": "bridged-liveliness",
            "key_exprs": all,
            "messages": ["declare_liveliness_subscriber"],
            "flows": ["ingress", "egress"],
            "permission": "allow",
        }));
        ids.push("bridged-liveliness");
    }
    serde_json::json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{ "id": "every-peer" }],
        "policies": [{ "id": "bridge-routes", "rules": ids, "subjects": ["every-peer"] }],
    })
}

/// `tcp/HOST:PORT` → (`tcp`, `HOST`), `[v6]` unbracketed; zenoh's `?…`
/// and `#…` parts ignored.
///
/// # Errors
/// [`BridgeError::Insecure`] for a protocol other than `tcp` or `tls`, or
/// no `HOST:PORT`.
pub fn split_endpoint(endpoint: &str) -> Result<(&str, &str), BridgeError> {
    let bare = endpoint.split(['?', '#']).next().unwrap_or("");
    let Some((proto, address)) = bare.split_once('/') else {
        return Err(insecure(format!(
            "{endpoint:?} is not a zenoh endpoint (tcp/HOST:PORT or tls/HOST:PORT)"
        )));
    };
    if proto != "tcp" && proto != "tls" {
        return Err(insecure(format!(
            "{endpoint}: the bridge speaks tcp/ and tls/ only"
        )));
    }
    let host = match address.strip_prefix('[') {
        Some(rest) => rest.split_once(']').map(|(h, _)| h),
        None => address.rsplit_once(':').map(|(h, _)| h),
    };
    match host {
        Some(h) if !h.is_empty() => Ok((proto, h)),
        _ => Err(insecure(format!("{endpoint}: expected {proto}/HOST:PORT"))),
    }
}

/// Loopback: `127.0.0.0/8`, `::1`, `localhost`. Anything else, the
/// unspecified `0.0.0.0` and `::` (every interface) and host names among
/// them, is the network.
pub fn is_loopback(host: &str) -> bool {
    match host.parse::<IpAddr>() {
        Ok(ip) => ip.is_loopback(),
        Err(_) => host.eq_ignore_ascii_case("localhost"),
    }
}

#[cfg(test)]
mod tests;
