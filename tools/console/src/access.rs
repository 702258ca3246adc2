//! Who may use the console. Anyone who reaches the page teaches the robot,
//! so every request passes three checks before any route sees it
//! ([`guard`], docs/console.md "Threat model"):
//!
//! 1. **Host** (421): the request's host name is one of this console's —
//!    the listen address, `localhost` / `127.0.0.1` / `[::1]` when it
//!    listens on loopback (or on every address), and the names given with
//!    `--allow-host`. A web page whose DNS name is rebound to 127.0.0.1
//!    sends its own name (`Host: evil.example:8080`) and is refused.
//! 2. **Origin** (403): a request that carries `Origin` (every browser
//!    POST, every cross-origin fetch) comes from a page of this console.
//! 3. **Token** (401): the per-run [`Token`] (256 bits from the OS RNG),
//!    printed as the URL to open (`http://127.0.0.1:8080/?token=…`). The
//!    first visit with `?token=` sets an `HttpOnly; SameSite=Strict` cookie
//!    (`Secure` with TLS) and redirects to the clean URL; afterwards the
//!    browser sends the cookie, and a script sends
//!    `Authorization: Bearer TOKEN`. Tokens are compared in constant time.
//!
//! Each refusal is a clear `{"error", "reason"}` answer and one more on its
//! counter ([`Refusal::Host`], [`Refusal::Origin`], [`Refusal::BadToken`],
//! [`Refusal::Unauthorized`]).
//!
//! # Examples
//!
//! ```
//! use sge_console::access::{Access, Token};
//!
//! let token = Token::parse("0123456789abcdef0123456789abcdef").unwrap();
//! let access = Access::new("127.0.0.1:8080".parse().unwrap(), &[], Some(token), false).unwrap();
//! assert!(access.host_allowed("localhost:8080"));
//! assert!(access.host_allowed("[::1]:9000")); // an ssh tunnel's port
//! assert!(!access.host_allowed("evil.example:8080")); // DNS rebinding
//! assert!(access.origin_allowed("http://127.0.0.1:8080"));
//! assert!(!access.origin_allowed("http://evil.example:8080"));
//! assert!(!access.origin_allowed("null"));
//! assert_eq!(access.cookie_name(), "sge_console_8080");
//!
//! // A fresh token per run: 64 hex digits.
//! let t = Token::generate().unwrap();
//! assert_eq!(t.as_str().len(), 64);
//! assert!(t.matches(t.as_str().as_bytes()));
//! ```

use std::fmt;
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};

use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;

use crate::http::{App, Refusal};

/// The environment variable that gives the console a fixed token (as
/// `sge study` does); `--token-file` wins over it.
pub const TOKEN_ENV: &str = "SGE_CONSOLE_TOKEN";
/// Random bytes in a generated token (256 bits).
pub const TOKEN_BYTES: usize = 32;
/// The fewest characters of a given token (128 bits as hex).
pub const TOKEN_MIN_LEN: usize = 32;
/// The most characters of a given token.
pub const TOKEN_MAX_LEN: usize = 256;

/// The console's access token. Its `Debug` does not show it.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Token(…)")
    }
}

/// Why a token could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    /// The OS random number generator failed.
    #[error("cannot draw a token from the OS random number generator: {0}")]
    Rng(String),
    /// A given token has the wrong form.
    #[error(
        "the token must be {TOKEN_MIN_LEN} to {TOKEN_MAX_LEN} characters of A-Z a-z 0-9 - . _ ~; {0}"
    )]
    Format(String),
    /// The token file cannot be read.
    #[error("cannot read the token file {path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The token file can be read by other users.
    #[error(
        "the token file {path} can be read by other users (mode {mode:o}): `chmod 600 {path}`"
    )]
    Permissions {
        /// The file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
}

impl Token {
    /// A new token: [`TOKEN_BYTES`] bytes from the OS RNG, as hex.
    ///
    /// # Errors
    /// [`TokenError::Rng`] if the OS RNG fails.
    pub fn generate() -> Result<Token, TokenError> {
        let mut bytes = [0u8; TOKEN_BYTES];
        getrandom::fill(&mut bytes).map_err(|e| TokenError::Rng(e.to_string()))?;
        Ok(Token(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// A given token (surrounding white space ignored): URL- and
    /// cookie-safe characters only, [`TOKEN_MIN_LEN`] to [`TOKEN_MAX_LEN`].
    ///
    /// # Errors
    /// [`TokenError::Format`] with what is wrong.
    pub fn parse(text: &str) -> Result<Token, TokenError> {
        let t = text.trim();
        if t.len() < TOKEN_MIN_LEN || t.len() > TOKEN_MAX_LEN {
            return Err(TokenError::Format(format!("got {} characters", t.len())));
        }
        if let Some(c) = t
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || "-._~".contains(*c)))
        {
            return Err(TokenError::Format(format!("got the character {c:?}")));
        }
        Ok(Token(t.to_string()))
    }

    /// The token in `path`, which only its owner may read.
    ///
    /// # Errors
    /// [`TokenError`]: unreadable, readable by others, or not a token.
    pub fn from_file(path: &Path) -> Result<Token, TokenError> {
        use std::os::unix::fs::PermissionsExt;
        let file_error = |source| TokenError::File {
            path: path.to_path_buf(),
            source,
        };
        let mode = std::fs::metadata(path)
            .map_err(file_error)?
            .permissions()
            .mode();
        if mode & 0o077 != 0 {
            return Err(TokenError::Permissions {
                path: path.to_path_buf(),
                mode: mode & 0o777,
            });
        }
        Token::parse(&std::fs::read_to_string(path).map_err(file_error)?)
    }

    /// The token's text (for the URL to open).
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `candidate` is this token, in time independent of where
    /// they differ.
    pub fn matches(&self, candidate: &[u8]) -> bool {
        self.0.as_bytes().ct_eq(candidate).into()
    }
}

/// Why the access rules could not be set.
#[derive(Debug, thiserror::Error)]
pub enum AccessError {
    /// An `--allow-host` that is not a host name or an IP address.
    #[error(
        "--allow-host {0:?} is not a host name or an IP address (no scheme, port or path: \
         --allow-host robot-pc.lab)"
    )]
    AllowHost(String),
    /// No token on an address that is not loopback.
    #[error(
        "--no-token on {0}, which is not loopback: anyone on the network could teach the robot; \
         keep the token, or listen on 127.0.0.1 and tunnel the page"
    )]
    NoTokenNotLoopback(SocketAddr),
}

/// The allow-lists, the token and its cookie.
#[derive(Debug, Clone)]
pub struct Access {
    hosts: Vec<String>,
    token: Option<Token>,
    cookie: String,
    tls: bool,
}

/// The host of a `Host` header or an authority (`name[:port]`,
/// `[v6][:port]`): lower case, without a trailing dot, IPv6 in brackets in
/// its canonical form; `None` if malformed.
pub fn host_of(authority: &str) -> Option<String> {
    let a = authority.trim().to_ascii_lowercase();
    let (host, port) = if let Some(rest) = a.strip_prefix('[') {
        let (inner, after) = rest.split_once(']')?;
        let v6: std::net::Ipv6Addr = inner.parse().ok()?;
        let port = match after {
            "" => None,
            p => Some(p.strip_prefix(':')?),
        };
        (format!("[{v6}]"), port)
    } else {
        let (h, port) = match a.split_once(':') {
            Some((h, p)) => (h, Some(p)),
            None => (a.as_str(), None),
        };
        let h = h.strip_suffix('.').unwrap_or(h);
        let name_ok = !h.is_empty()
            && h.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'-' || b == b'_');
        if !name_ok {
            return None;
        }
        (h.to_string(), port)
    };
    match port {
        Some(p) if !p.bytes().all(|b| b.is_ascii_digit()) => None,
        _ => Some(host),
    }
}

/// An `--allow-host` value as the form [`host_of`] gives (`::1` → `[::1]`).
fn allowed_name(name: &str) -> Result<String, AccessError> {
    let n = name.trim();
    if let Ok(IpAddr::V6(v6)) = n.trim_matches(['[', ']']).parse::<IpAddr>() {
        return Ok(format!("[{v6}]"));
    }
    match host_of(n) {
        Some(h) if h == n.to_ascii_lowercase().trim_end_matches('.') => Ok(h),
        _ => Err(AccessError::AllowHost(name.to_string())),
    }
}

impl Access {
    /// The rules for a console on `listen` (the bound address), with the
    /// extra names `allow_hosts`, the token (`None`: `--no-token`, loopback
    /// only) and whether it serves TLS.
    ///
    /// # Errors
    /// [`AccessError`]: a bad `--allow-host`, or no token off loopback.
    pub fn new(
        listen: SocketAddr,
        allow_hosts: &[String],
        token: Option<Token>,
        tls: bool,
    ) -> Result<Access, AccessError> {
        let ip = listen.ip();
        if token.is_none() && !ip.is_loopback() {
            return Err(AccessError::NoTokenNotLoopback(listen));
        }
        let mut hosts = Vec::new();
        if !ip.is_unspecified() {
            hosts.push(match ip {
                IpAddr::V4(v4) => v4.to_string(),
                IpAddr::V6(v6) => format!("[{v6}]"),
            });
        }
        if ip.is_loopback() || ip.is_unspecified() {
            hosts.extend(["localhost", "127.0.0.1", "[::1]"].map(String::from));
        }
        for name in allow_hosts {
            hosts.push(allowed_name(name)?);
        }
        hosts.sort();
        hosts.dedup();
        Ok(Access {
            hosts,
            token,
            cookie: format!("sge_console_{}", listen.port()),
            tls,
        })
    }

    /// The host names requests may carry.
    pub fn hosts(&self) -> &[String] {
        &self.hosts
    }

    /// The token, if one is required.
    pub fn token(&self) -> Option<&Token> {
        self.token.as_ref()
    }

    /// The cookie's name: one per port, so two consoles on one machine do
    /// not overwrite each other's cookie.
    pub fn cookie_name(&self) -> &str {
        &self.cookie
    }

    /// Whether a `Host` header (or a URL's authority) names this console.
    pub fn host_allowed(&self, host: &str) -> bool {
        host_of(host).is_some_and(|h| self.hosts.contains(&h))
    }

    /// Whether an `Origin` header is a page of this console: its scheme
    /// (`https` with TLS, else `http`) and an allowed host; `null` is not.
    pub fn origin_allowed(&self, origin: &str) -> bool {
        let scheme = if self.tls { "https://" } else { "http://" };
        origin
            .strip_prefix(scheme)
            .filter(|rest| !rest.contains('/'))
            .is_some_and(|authority| self.host_allowed(authority))
    }

    /// The `Set-Cookie` value that carries the token.
    pub fn set_cookie(&self) -> Option<String> {
        self.token.as_ref().map(|t| {
            format!(
                "{}={}; Path=/; HttpOnly; SameSite=Strict{}",
                self.cookie,
                t.as_str(),
                if self.tls { "; Secure" } else { "" }
            )
        })
    }

    /// Whether `headers` carry the token (the cookie or `Authorization:
    /// Bearer`); always with `--no-token`.
    pub fn authorized(&self, headers: &HeaderMap) -> bool {
        let Some(token) = &self.token else {
            return true;
        };
        let bearer = headers
            .get_all(header::AUTHORIZATION)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .filter_map(|v| v.split_once(' '))
            .any(|(scheme, t)| {
                scheme.eq_ignore_ascii_case("bearer") && token.matches(t.trim().as_bytes())
            });
        bearer
            || headers
                .get_all(header::COOKIE)
                .iter()
                .filter_map(|v| v.to_str().ok())
                .flat_map(|v| v.split(';'))
                .filter_map(|c| c.trim().split_once('='))
                .any(|(name, value)| name == self.cookie && token.matches(value.as_bytes()))
    }
}

/// The value of `token=` in a query string, if any.
fn token_param(query: Option<&str>) -> Option<&str> {
    query?.split('&').find_map(|p| p.strip_prefix("token="))
}

/// `path` with the query `query` less its `token=` parameter.
fn clean_location(path: &str, query: Option<&str>) -> String {
    let rest: Vec<&str> = query
        .unwrap_or_default()
        .split('&')
        .filter(|p| !p.is_empty() && !p.starts_with("token="))
        .collect();
    if rest.is_empty() {
        path.to_string()
    } else {
        format!("{path}?{}", rest.join("&"))
    }
}

/// The text of a header for a message: at most 60 characters.
fn shown(v: &str) -> String {
    v.chars().take(60).collect()
}

/// The Host (and a URL's authority) check; the refusal if it fails.
fn check_host(app: &App, req: &Request) -> Result<(), Response> {
    let access = app.access();
    let host = req
        .headers()
        .get(header::HOST)
        .map(|v| v.to_str().unwrap_or("?"));
    let authority = req.uri().authority().map(|a| a.as_str());
    if host.is_none() && authority.is_none() {
        return Err(app
            .refuse(Refusal::Host, "the request has no Host header")
            .into_response());
    }
    for name in host.into_iter().chain(authority) {
        if !access.host_allowed(name) {
            let why = format!(
                "{:?} is not a name of this console (it answers to {}); start sge console \
                 with --allow-host NAME to add one",
                shown(name),
                access.hosts().join(", ")
            );
            return Err(app.refuse(Refusal::Host, why).into_response());
        }
    }
    Ok(())
}

/// The first visit's `?token=`: the cookie and a redirect to the clean
/// URL, or a refusal.
fn token_visit(app: &App, req: &Request, given: &str) -> Response {
    let access = app.access();
    if let Some(token) = access.token() {
        if !token.matches(given.as_bytes()) {
            return app
                .refuse(
                    Refusal::BadToken,
                    "the token in the URL is not this console's: open the URL that sge console \
                     printed when it started (a new token every run)",
                )
                .into_response();
        }
    }
    let location = clean_location(req.uri().path(), req.uri().query());
    let mut r = (StatusCode::SEE_OTHER, [(header::CACHE_CONTROL, "no-store")]).into_response();
    if let Ok(v) = HeaderValue::from_str(&location) {
        r.headers_mut().insert(header::LOCATION, v);
    }
    if let Some(v) = access
        .set_cookie()
        .and_then(|c| HeaderValue::from_str(&c).ok())
    {
        r.headers_mut().insert(header::SET_COOKIE, v);
    }
    r
}

/// The middleware in front of every route: Host, Origin, token (see the
/// module docs); every answer also gets headers that keep the page out of
/// frames and the token out of `Referer`.
pub(crate) async fn guard(State(app): State<App>, req: Request, next: Next) -> Response {
    let mut response = match check(&app, &req) {
        Ok(()) => next.run(req).await,
        Err(r) => r,
    };
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("frame-ancestors 'none'"),
    );
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    response
}

/// Host, Origin and token; `Err` is the answer to send instead.
fn check(app: &App, req: &Request) -> Result<(), Response> {
    check_host(app, req)?;
    let access = app.access();
    if let Some(origin) = req.headers().get(header::ORIGIN) {
        let o = origin.to_str().unwrap_or("?");
        if !access.origin_allowed(o) {
            let why = format!(
                "requests from the page {:?} are refused: only this console's own page may \
                 teach through it",
                shown(o)
            );
            return Err(app.refuse(Refusal::Origin, why).into_response());
        }
    }
    if req.method() == Method::GET {
        if let Some(given) = token_param(req.uri().query()) {
            return Err(token_visit(app, req, given));
        }
    }
    if !access.authorized(req.headers()) {
        let mut r = app
            .refuse(
                Refusal::Unauthorized,
                "this console needs its token: open the URL with ?token= that sge console \
                 printed, or send Authorization: Bearer TOKEN (docs/console.md)",
            )
            .into_response();
        r.headers_mut().insert(
            header::WWW_AUTHENTICATE,
            HeaderValue::from_static("Bearer realm=\"sge console\""),
        );
        return Err(r);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
