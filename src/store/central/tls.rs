//! TLS to the central store, with libpq's `sslmode` and `sslrootcert`
//! (PostgreSQL manual, "SSL Support" 34.19, table "SSL Mode
//! Descriptions"), through rustls.
//!
//! tokio-postgres knows only `disable`, `prefer` and `require` and no
//! `sslrootcert`, so [`TlsSettings::take_from_url`] takes both out of the
//! URL (else `PGSSLMODE` / `PGSSLROOTCERT`) and this module chooses the
//! mode and the rustls verifier: `disable`, `allow`, `prefer` (default) and
//! `require` (unchecked unless a root file exists) as libpq; `verify-ca`
//! against `sslrootcert` (default `~/.postgresql/root.crt`); `verify-full`
//! also the host; `sslrootcert=system` the system's roots (libpq 16). What
//! each mode does: see docs/reference/record-internals.md, "The central
//! store".

use std::path::PathBuf;
use std::sync::Arc;

use rustls::DigitallySignedStruct;
use rustls::client::WebPkiServerVerifier;
use rustls::client::danger::{HandshakeSignatureValid, ServerCertVerified, ServerCertVerifier};
use rustls::crypto::CryptoProvider;
use rustls::pki_types::{CertificateDer, ServerName, UnixTime};

use super::CentralError;

/// libpq's `sslmode` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SslMode {
    /// No TLS.
    Disable,
    /// Plain first; TLS only if the server refuses plain.
    Allow,
    /// TLS if the server offers it (libpq's default).
    Prefer,
    /// TLS or no connection.
    Require,
    /// TLS, the server's certificate chained to a trusted root.
    VerifyCa,
    /// As `VerifyCa`, and the certificate names the host.
    VerifyFull,
}

impl SslMode {
    fn parse(s: &str) -> Option<SslMode> {
        Some(match s {
            "disable" => SslMode::Disable,
            "allow" => SslMode::Allow,
            "prefer" => SslMode::Prefer,
            "require" => SslMode::Require,
            "verify-ca" => SslMode::VerifyCa,
            "verify-full" => SslMode::VerifyFull,
            _ => return None,
        })
    }
}

/// Where the trusted roots come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RootCert {
    /// A PEM file of one or more certificates.
    File(PathBuf),
    /// The system's trusted roots (`sslrootcert=system`).
    System,
}

/// The TLS settings of a connection.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsSettings {
    /// The mode.
    pub mode: SslMode,
    /// `sslrootcert`, if given.
    pub root_cert: Option<RootCert>,
}

/// `%XX` escapes of a URL query value decoded (`+` is kept: libpq does).
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl TlsSettings {
    /// Takes `sslmode` and `sslrootcert` out of `url`'s query; returns the
    /// URL without them and the settings (from `PGSSLMODE` and
    /// `PGSSLROOTCERT` where the URL gives none; `prefer` by default;
    /// `verify-full` by default with `sslrootcert=system`). `Err`: what is
    /// wrong, for the caller to name with the redacted URL.
    pub fn take_from_url(url: &str) -> Result<(String, TlsSettings), String> {
        let (head, query) = url.split_once('?').unwrap_or((url, ""));
        let (mut mode, mut root) = (None, None);
        let mut kept = Vec::new();
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
            match k {
                "sslmode" => mode = Some(percent_decode(v)),
                "sslrootcert" => root = Some(percent_decode(v)),
                _ => kept.push(pair),
            }
        }
        let env = |name| std::env::var(name).ok().filter(|v: &String| !v.is_empty());
        let mode = mode.or_else(|| env("PGSSLMODE"));
        let root = root.or_else(|| env("PGSSLROOTCERT")).map(|r| {
            if r == "system" {
                RootCert::System
            } else {
                RootCert::File(PathBuf::from(r))
            }
        });
        let mode = match mode.as_deref() {
            None if root == Some(RootCert::System) => SslMode::VerifyFull,
            None => SslMode::Prefer,
            Some(m) => SslMode::parse(m).ok_or_else(|| {
                format!(
                    "sslmode {m:?} is not one of disable, allow, prefer, require, verify-ca, verify-full"
                )
            })?,
        };
        if root == Some(RootCert::System) && mode != SslMode::VerifyFull {
            return Err(format!(
                "sslrootcert=system needs sslmode=verify-full (libpq refuses {mode:?} with it: \
                 the system's roots are for names, not for a private CA)"
            ));
        }
        let url = if kept.is_empty() {
            head.to_string()
        } else {
            format!("{head}?{}", kept.join("&"))
        };
        Ok((
            url,
            TlsSettings {
                mode,
                root_cert: root,
            },
        ))
    }

    /// The roots to check the server's certificate against: `sslrootcert`,
    /// else `~/.postgresql/root.crt` if it exists. `None`: not checked
    /// (only for `allow`, `prefer` and `require`).
    fn roots(&self) -> Result<Option<rustls::RootCertStore>, CentralError> {
        let default = || {
            std::env::var_os("HOME")
                .map(|h| PathBuf::from(h).join(".postgresql").join("root.crt"))
                .filter(|p| p.exists())
                .map(RootCert::File)
        };
        let verify = matches!(self.mode, SslMode::VerifyCa | SslMode::VerifyFull);
        let Some(source) = self.root_cert.clone().or_else(default) else {
            if verify {
                return Err(CentralError::Tls(
                    "sslmode verify-ca/verify-full needs the CA's certificate: give \
                     sslrootcert=FILE (or sslrootcert=system), or put it in ~/.postgresql/root.crt"
                        .into(),
                ));
            }
            return Ok(None);
        };
        let mut roots = rustls::RootCertStore::empty();
        match source {
            RootCert::System => {
                for cert in rustls_native_certs::load_native_certs().certs {
                    let _ = roots.add(cert);
                }
            }
            RootCert::File(path) => {
                use rustls::pki_types::pem::PemObject;
                let bad = |e: &dyn std::fmt::Display| {
                    CentralError::Tls(format!("root certificate file {}: {e}", path.display()))
                };
                for cert in CertificateDer::pem_file_iter(&path).map_err(|e| bad(&e))? {
                    roots.add(cert.map_err(|e| bad(&e))?).map_err(|e| bad(&e))?;
                }
                if roots.is_empty() {
                    return Err(bad(&"holds no PEM certificate"));
                }
            }
        }
        Ok(Some(roots))
    }

    /// The rustls connector of these settings (ring provider).
    pub fn connector(&self) -> Result<tokio_postgres_rustls::MakeRustlsConnect, CentralError> {
        // ring: the provider this crate enables itself (aws-lc-rs is in the
        // build only through rerun's features). rustls 0.23.48 deprecates it
        // for lacking post-quantum key exchange, which a lab network's
        // PostgreSQL connection does not need yet.
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let chain = match self.roots()? {
            Some(roots) => Some(
                WebPkiServerVerifier::builder_with_provider(Arc::new(roots), provider.clone())
                    .build()
                    .map_err(|e| CentralError::Tls(e.to_string()))?,
            ),
            None => None,
        };
        let verifier = Verifier {
            chain,
            check_name: self.mode == SslMode::VerifyFull,
            provider: provider.clone(),
        };
        let config = rustls::ClientConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()
            .map_err(|e| CentralError::Tls(e.to_string()))?
            .dangerous()
            .with_custom_certificate_verifier(Arc::new(verifier))
            .with_no_client_auth();
        Ok(tokio_postgres_rustls::MakeRustlsConnect::new(config))
    }
}

/// The server-certificate check of an sslmode: `chain` (None: none), the
/// host name too if `check_name`. The handshake's signature is always
/// checked against the certificate's key.
#[derive(Debug)]
struct Verifier {
    chain: Option<Arc<WebPkiServerVerifier>>,
    check_name: bool,
    provider: Arc<CryptoProvider>,
}

impl ServerCertVerifier for Verifier {
    fn verify_server_cert(
        &self,
        end_entity: &CertificateDer<'_>,
        intermediates: &[CertificateDer<'_>],
        server_name: &ServerName<'_>,
        ocsp: &[u8],
        now: UnixTime,
    ) -> Result<ServerCertVerified, rustls::Error> {
        let Some(chain) = &self.chain else {
            return Ok(ServerCertVerified::assertion());
        };
        // WebPkiServerVerifier checks the chain first, then the name: a
        // name error means the chain is good (enough for verify-ca).
        match chain.verify_server_cert(end_entity, intermediates, server_name, ocsp, now) {
            Err(rustls::Error::InvalidCertificate(
                rustls::CertificateError::NotValidForName
                | rustls::CertificateError::NotValidForNameContext { .. },
            )) if !self.check_name => Ok(ServerCertVerified::assertion()),
            r => r,
        }
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls12_signature(
            message,
            cert,
            dss,
            &self.provider.signature_verification_algorithms,
        )
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls13_signature(
            message,
            cert,
            dss,
            &self.provider.signature_verification_algorithms,
        )
    }

    fn supported_verify_schemes(&self) -> Vec<rustls::SignatureScheme> {
        self.provider
            .signature_verification_algorithms
            .supported_schemes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sslmode_and_sslrootcert_leave_the_url() {
        let (url, s) = TlsSettings::take_from_url(
            "postgresql://u@h/db?sslmode=verify-ca&application_name=x&sslrootcert=%2Ftmp%2Fca.crt",
        )
        .unwrap();
        assert_eq!(url, "postgresql://u@h/db?application_name=x");
        assert_eq!(s.mode, SslMode::VerifyCa);
        assert_eq!(s.root_cert, Some(RootCert::File("/tmp/ca.crt".into())));
        let (url, s) =
            TlsSettings::take_from_url("postgresql://u@h/db?sslrootcert=system").unwrap();
        assert_eq!(
            (url.as_str(), s.mode),
            ("postgresql://u@h/db", SslMode::VerifyFull)
        );
        assert!(TlsSettings::take_from_url("postgresql://h/db?sslmode=sometimes").is_err());
        assert!(
            TlsSettings::take_from_url("postgresql://h/db?sslmode=require&sslrootcert=system")
                .is_err()
        );
    }

    #[test]
    fn verify_modes_need_a_root_certificate() {
        let s = TlsSettings {
            mode: SslMode::VerifyFull,
            root_cert: Some(RootCert::File("/nonexistent/root.crt".into())),
        };
        let e = s.connector().err().expect("a missing file is an error");
        assert!(e.to_string().contains("/nonexistent/root.crt"), "{e}");
    }
}
