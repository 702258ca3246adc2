//! Optional TLS for the console (`--tls-cert PEM --tls-key PEM`): rustls
//! with the ring provider, TLS 1.2 and 1.3, HTTP/1.1 by ALPN. With TLS the
//! token's cookie is `Secure` ([`crate::access::Access`]) and the page's
//! `Origin` is `https://…`.
//!
//! # Examples
//!
//! ```no_run
//! use std::path::Path;
//! let acceptor = sge_console::tls::acceptor(Path::new("cert.pem"), Path::new("key.pem"))?;
//! # Ok::<(), sge_console::tls::TlsError>(())
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};

/// Why the TLS configuration could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// The certificate file is unreadable or not PEM.
    #[error("cannot read the certificate chain {path}: {why}")]
    Cert {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// The certificate file holds no certificate.
    #[error("{0} holds no PEM certificate (-----BEGIN CERTIFICATE-----)")]
    NoCert(PathBuf),
    /// The key file is unreadable or holds no private key.
    #[error("cannot read the private key {path}: {why}")]
    Key {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// rustls refused the pair (a key that does not match, an unsupported key type).
    #[error("the certificate and key cannot be used: {0}")]
    Config(#[from] rustls::Error),
}

/// The TLS acceptor for the certificate chain `cert` and private key `key`
/// (PEM files).
///
/// # Errors
/// [`TlsError`]: an unreadable or empty file, or a pair rustls refuses.
pub fn acceptor(cert: &Path, key: &Path) -> Result<tokio_rustls::TlsAcceptor, TlsError> {
    let certs: Vec<CertificateDer<'static>> = CertificateDer::pem_file_iter(cert)
        .map_err(|e| TlsError::Cert {
            path: cert.to_path_buf(),
            why: e.to_string(),
        })?
        .collect::<Result<_, _>>()
        .map_err(|e| TlsError::Cert {
            path: cert.to_path_buf(),
            why: e.to_string(),
        })?;
    if certs.is_empty() {
        return Err(TlsError::NoCert(cert.to_path_buf()));
    }
    let key = PrivateKeyDer::from_pem_file(key).map_err(|e| TlsError::Key {
        path: key.to_path_buf(),
        why: e.to_string(),
    })?;
    // ring rather than aws-lc-rs: it builds with a C compiler alone (no
    // CMake, no NASM). rustls deprecates it for lacking post-quantum key
    // exchange, which a lab console on loopback or a LAN can do without.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let mut config = rustls::ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()?
        .with_no_client_auth()
        .with_single_cert(certs, key)?;
    config.alpn_protocols = vec![b"http/1.1".to_vec()];
    Ok(tokio_rustls::TlsAcceptor::from(Arc::new(config)))
}
