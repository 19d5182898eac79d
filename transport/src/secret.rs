//! The secret of an experiment across hosts (issue 16): a certificate authority made for that one
//! experiment, whose holders are its members.
//!
//! The secret is the authority's certificate and private key. Every process of the experiment
//! (the orchestrator, each agent) makes its own short-lived key pair at start and signs its
//! certificate with the authority's key ([`Secret::identity`]); Zenoh's TLS then checks both ends
//! of every link against the authority alone (mutual TLS): a process without the secret cannot
//! complete a handshake, so it can neither join, read nor send. Keys come from the system's
//! random source (`ring`), never from the run seed: results depend on the seed, secrets must not.
//!
//! On disk (`arson keygen`, `--key-file`) the secret is a text file of two PEM blocks, the
//! certificate then the key, readable by its owner only (mode 0600: a file others may read is
//! refused, as ssh refuses such a key).

use std::io::Read;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use base64::Engine as _;
use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose, PublicKeyData as _, SanType,
};

/// Largest secret read (a secret is about 1 KB).
pub const MAX_SECRET_BYTES: usize = 64 * 1024;

const CERT_BEGIN: &str = "-----BEGIN CERTIFICATE-----";
const CERT_END: &str = "-----END CERTIFICATE-----";
const KEY_BEGIN: &str = "-----BEGIN PRIVATE KEY-----";
const KEY_END: &str = "-----END PRIVATE KEY-----";

/// Why a secret could not be made, read or written.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecretError {
    /// The certificate library failed to make or sign a certificate.
    #[error("making a certificate: {0}")]
    Certificate(String),
    /// The file (or standard input) could not be read.
    #[error("reading the experiment secret from {from}: {message}")]
    Read {
        /// The path, or `standard input`.
        from: String,
        /// What the system said.
        message: String,
    },
    /// The file may be read by others than its owner.
    #[error(
        "the experiment secret {path} may be read by others (mode {mode:04o}): anyone holding it \
         can join the experiment; allowed: readable by its owner only (chmod 600 {path})"
    )]
    TooOpen {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// The text is not a secret.
    #[error(
        "{from} is not an ARSOn experiment secret ({what}); allowed: a file made by `arson keygen` \
         (a PEM certificate, then its PEM private key)"
    )]
    Malformed {
        /// The path, or `standard input`.
        from: String,
        /// What is wrong.
        what: String,
    },
    /// `arson keygen` would overwrite a file.
    #[error(
        "{0} exists: an experiment secret is never overwritten; choose another path or remove it"
    )]
    Exists(PathBuf),
    /// The file could not be written.
    #[error("writing the experiment secret {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        message: String,
    },
}

fn cert_err(e: rcgen::Error) -> SecretError {
    SecretError::Certificate(e.to_string())
}

/// An experiment's certificate authority (its certificate and private key, PEM).
#[derive(Clone, PartialEq, Eq)]
pub struct Secret {
    ca_cert_pem: String,
    ca_key_pem: String,
}

impl std::fmt::Debug for Secret {
    // Never the key, in any log.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Secret").finish_non_exhaustive()
    }
}

/// One process's certificate, signed by the experiment's authority, and its private key (PEM).
#[derive(Clone)]
pub struct Identity {
    /// The certificate.
    pub cert_pem: String,
    /// Its private key.
    pub key_pem: String,
}

impl std::fmt::Debug for Identity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Identity").finish_non_exhaustive()
    }
}

/// The bytes between a PEM block's markers, decoded; `None` if the block is missing or bad.
fn pem_body(text: &str, begin: &str, end: &str) -> Option<Vec<u8>> {
    let start = text.find(begin)? + begin.len();
    let stop = start + text[start..].find(end)?;
    let body: String = text[start..stop].split_whitespace().collect();
    base64::engine::general_purpose::STANDARD.decode(body).ok()
}

/// The PEM block from `begin` to its `end`, markers included.
fn pem_block<'a>(text: &'a str, begin: &str, end: &str) -> Option<&'a str> {
    let start = text.find(begin)?;
    let stop = start + text[start..].find(end)? + end.len();
    Some(&text[start..stop])
}

impl Secret {
    /// A new authority, for one experiment.
    pub fn generate() -> Result<Self, SecretError> {
        let key = KeyPair::generate().map_err(cert_err)?;
        let mut params = CertificateParams::default();
        let mut name = DistinguishedName::new();
        name.push(DnType::CommonName, "ARSOn experiment authority");
        params.distinguished_name = name;
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![
            KeyUsagePurpose::KeyCertSign,
            KeyUsagePurpose::DigitalSignature,
        ];
        let cert = params.self_signed(&key).map_err(cert_err)?;
        Ok(Self {
            ca_cert_pem: cert.pem(),
            ca_key_pem: key.serialize_pem(),
        })
    }

    /// The secret as the text of its file.
    pub fn to_pem(&self) -> String {
        format!(
            "# An ARSOn experiment secret: whoever holds this file can join the experiment.\n\
             # Keep it readable by its owner only (chmod 600).\n{}{}",
            self.ca_cert_pem, self.ca_key_pem
        )
    }

    /// The secret in `text`; `from` names where it came from, for errors. Checks that the key
    /// belongs to the certificate.
    pub fn from_pem(text: &str, from: &str) -> Result<Self, SecretError> {
        let malformed = |what: &str| SecretError::Malformed {
            from: from.to_string(),
            what: what.to_string(),
        };
        let cert =
            pem_block(text, CERT_BEGIN, CERT_END).ok_or_else(|| malformed("no certificate"))?;
        let key = pem_block(text, KEY_BEGIN, KEY_END).ok_or_else(|| malformed("no private key"))?;
        let cert_der = pem_body(text, CERT_BEGIN, CERT_END)
            .ok_or_else(|| malformed("a damaged certificate"))?;
        let pair = KeyPair::from_pem(key).map_err(|_| malformed("a damaged private key"))?;
        // The certificate holds its key's public part verbatim (its SubjectPublicKeyInfo).
        let spki = pair.subject_public_key_info();
        if !cert_der.windows(spki.len()).any(|w| w == spki.as_slice()) {
            return Err(malformed("the private key is not the certificate's"));
        }
        let is_authority = x509_parser::parse_x509_certificate(&cert_der)
            .map_err(|_| malformed("a damaged certificate"))?
            .1
            .is_ca();
        if !is_authority {
            return Err(malformed("a certificate that is not an authority's"));
        }
        Issuer::from_ca_cert_pem(cert, pair).map_err(|_| malformed("a damaged certificate"))?;
        Ok(Self {
            ca_cert_pem: format!("{cert}\n"),
            ca_key_pem: format!("{key}\n"),
        })
    }

    /// The secret in the file `path`, or on standard input for `-` (how the orchestrator hands it
    /// to the agents it launches). A file others may read is refused.
    pub fn read(path: &Path) -> Result<Self, SecretError> {
        let mut text = String::new();
        let from = if path == Path::new("-") {
            "standard input".to_string()
        } else {
            path.display().to_string()
        };
        let read_err = |e: std::io::Error| SecretError::Read {
            from: from.clone(),
            message: e.to_string(),
        };
        if path == Path::new("-") {
            std::io::stdin()
                .lock()
                .take(MAX_SECRET_BYTES as u64)
                .read_to_string(&mut text)
                .map_err(read_err)?;
        } else {
            let file = std::fs::File::open(path).map_err(read_err)?;
            let mode = file.metadata().map_err(read_err)?.permissions().mode();
            if mode & 0o077 != 0 {
                return Err(SecretError::TooOpen {
                    path: from,
                    mode: mode & 0o7777,
                });
            }
            file.take(MAX_SECRET_BYTES as u64)
                .read_to_string(&mut text)
                .map_err(read_err)?;
        }
        Self::from_pem(&text, &from)
    }

    /// Writes the secret to a new file `path`, readable by its owner only; never overwrites.
    pub fn write_new(&self, path: &Path) -> Result<(), SecretError> {
        use std::io::Write as _;
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(path)
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::AlreadyExists => SecretError::Exists(path.to_path_buf()),
                _ => SecretError::Write {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                },
            })?;
        file.write_all(self.to_pem().as_bytes())
            .and_then(|()| file.sync_all())
            .map_err(|e| SecretError::Write {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    }

    /// The authority's certificate (PEM), which every end checks the other against.
    pub fn authority_pem(&self) -> &str {
        &self.ca_cert_pem
    }

    /// A new key pair and its certificate, signed by the authority, for `name`: the
    /// orchestrator's names the host the agents connect to (an IP address or a DNS name; the
    /// agents check it), an agent's its UAV. `server` says which side of TLS it serves.
    pub fn identity(&self, name: &str, server: bool) -> Result<Identity, SecretError> {
        let ca_key = KeyPair::from_pem(&self.ca_key_pem).map_err(cert_err)?;
        let issuer = Issuer::from_ca_cert_pem(&self.ca_cert_pem, ca_key).map_err(cert_err)?;
        let key = KeyPair::generate().map_err(cert_err)?;
        let mut params = CertificateParams::default();
        let mut dn = DistinguishedName::new();
        dn.push(DnType::CommonName, name);
        params.distinguished_name = dn;
        params.use_authority_key_identifier_extension = true;
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        if server {
            let san = match name.trim_start_matches('[').trim_end_matches(']').parse() {
                Ok(ip) => SanType::IpAddress(ip),
                Err(_) => SanType::DnsName(name.try_into().map_err(cert_err)?),
            };
            params.subject_alt_names = vec![san];
            params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth];
        } else {
            params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ClientAuth];
        }
        let cert = params.signed_by(&key, &issuer).map_err(cert_err)?;
        Ok(Identity {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_secret_reads_back_from_its_file_and_refuses_what_is_not_one() {
        let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        let text = secret.to_pem();
        assert_eq!(
            Secret::from_pem(&text, "x").unwrap_or_else(|e| panic!("{e}")),
            secret
        );
        let other = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        assert_ne!(other, secret, "two experiments never share a secret");
        // Another authority's key with this certificate.
        let mixed = format!("{}{}", secret.ca_cert_pem, other.ca_key_pem);
        let e = Secret::from_pem(&mixed, "mixed.key")
            .err()
            .unwrap_or_else(|| panic!("accepted"))
            .to_string();
        assert!(e.contains("not the certificate's"), "{e}");
        let e = Secret::from_pem(&secret.ca_key_pem, "k")
            .err()
            .unwrap_or_else(|| panic!("accepted"))
            .to_string();
        assert!(e.contains("no certificate"), "{e}");
        let e = Secret::from_pem(&secret.ca_cert_pem, "c")
            .err()
            .unwrap_or_else(|| panic!("accepted"))
            .to_string();
        assert!(e.contains("no private key"), "{e}");
        let damaged = text.replacen("MI", "M!", 1);
        assert!(Secret::from_pem(&damaged, "d").is_err());
        // A signed identity is not an authority.
        let id = secret
            .identity("uav 0", false)
            .unwrap_or_else(|e| panic!("{e}"));
        let e = Secret::from_pem(&format!("{}{}", id.cert_pem, id.key_pem), "leaf")
            .err()
            .unwrap_or_else(|| panic!("accepted"))
            .to_string();
        assert!(e.contains("not an authority"), "{e}");
    }

    #[test]
    fn a_secret_file_is_private_and_never_overwritten() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("exp.key");
        let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        secret.write_new(&path).unwrap_or_else(|e| panic!("{e}"));
        let mode = std::fs::metadata(&path)
            .unwrap_or_else(|e| panic!("{e}"))
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(
            Secret::read(&path).unwrap_or_else(|e| panic!("{e}")),
            secret
        );
        let e = Secret::generate()
            .unwrap_or_else(|e| panic!("{e}"))
            .write_new(&path)
            .err()
            .unwrap_or_else(|| panic!("accepted"));
        assert!(matches!(e, SecretError::Exists(_)), "{e}");
        assert_eq!(
            Secret::read(&path).unwrap_or_else(|e| panic!("{e}")),
            secret,
            "not overwritten"
        );
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644))
            .unwrap_or_else(|e| panic!("{e}"));
        let e = Secret::read(&path)
            .err()
            .unwrap_or_else(|| panic!("accepted"))
            .to_string();
        assert!(e.contains("mode 0644") && e.contains("chmod 600"), "{e}");
    }

    #[test]
    fn the_debug_form_shows_no_key() {
        let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        let shown = format!(
            "{secret:?} {:?}",
            secret
                .identity("10.0.0.1", true)
                .unwrap_or_else(|e| panic!("{e}"))
        );
        assert!(
            !shown.contains("PRIVATE") && !shown.contains("MI"),
            "{shown}"
        );
    }
}
