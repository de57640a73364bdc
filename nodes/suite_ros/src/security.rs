//! SROS2 (DDS Security) chosen by the environment, read as rcl reads it:
//! `ROS_SECURITY_ENABLE=true` turns it on (any other value, or none, leaves it off);
//! `ROS_SECURITY_STRATEGY=Enforce` makes a missing or invalid security file a start-up error,
//! any other value is permissive (a warning, then the node runs without security);
//! `ROS_SECURITY_KEYSTORE` is the keystore; the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else
//! the `--enclave` ros-arg, else the node's fully qualified name (rcl's default is `/`: here each
//! process is one node, so each node gets its own identity and permissions by default). The
//! enclave's directory is `<keystore>/enclaves/<enclave>`, holding the six files DDS Security
//! reads, with the names rmw_dds_common gives them ([`FILES`]).

use std::path::{Path, PathBuf};

use ros2_client::Context;

/// The files of an enclave, in the order they are checked.
pub const FILES: [&str; 6] =
    ["identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"];

/// What to do when security is asked for but cannot be set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start (`ROS_SECURITY_STRATEGY=Enforce`).
    Enforce,
    /// Warn and run without security (any other value).
    Permissive,
}

/// The security environment of a process (read once, then resolved without side effects).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SecurityEnv {
    pub enable: Option<String>,
    pub strategy: Option<String>,
    pub keystore: Option<String>,
    pub enclave_override: Option<String>,
}

impl SecurityEnv {
    pub fn from_process() -> SecurityEnv {
        let var = |n: &str| std::env::var(n).ok();
        SecurityEnv {
            enable: var("ROS_SECURITY_ENABLE"),
            strategy: var("ROS_SECURITY_STRATEGY"),
            keystore: var("ROS_SECURITY_KEYSTORE"),
            enclave_override: var("ROS_SECURITY_ENCLAVE_OVERRIDE"),
        }
    }

    pub fn strategy(&self) -> Strategy {
        if self.strategy.as_deref() == Some("Enforce") {
            Strategy::Enforce
        } else {
            Strategy::Permissive
        }
    }
}

/// The enclave a node runs in, with its directory.
#[derive(Debug, Clone, PartialEq)]
pub struct Enclave {
    pub name: String,
    pub dir: PathBuf,
    pub strategy: Strategy,
}

/// Why security could not be set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SecurityError(pub String);

impl std::fmt::Display for SecurityError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "security: {}", self.0)
    }
}

/// A security set-up that failed for `why`: under Enforce the error, under permissive a warning
/// (then `Ok`: the caller runs without security).
pub fn refuse(strategy: Strategy, why: String) -> Result<(), SecurityError> {
    match strategy {
        Strategy::Enforce => Err(SecurityError(format!("{why} (ROS_SECURITY_STRATEGY=Enforce)"))),
        Strategy::Permissive => {
            log::warn!("security: {why}; running WITHOUT security (permissive)");
            Ok(())
        }
    }
}

/// `Ok(None)`: run without security (off, or permissive after a warning logged here);
/// `Ok(Some)`: the enclave whose six files exist; `Err`: enforce and something is missing.
pub fn resolve(env: &SecurityEnv, enclave_arg: Option<&str>, fqn: &str) -> Result<Option<Enclave>, SecurityError> {
    if env.enable.as_deref() != Some("true") {
        return Ok(None);
    }
    let strategy = env.strategy();
    let refuse = |why: String| refuse(strategy, why).map(|()| None);
    let Some(keystore) = env.keystore.as_deref().filter(|k| !k.is_empty()) else {
        return refuse("ROS_SECURITY_ENABLE is true but ROS_SECURITY_KEYSTORE is not set".into());
    };
    let name = env.enclave_override.as_deref().filter(|e| !e.is_empty()).or(enclave_arg).unwrap_or(fqn);
    if !name.starts_with('/') || name.split('/').any(|p| p == "..") {
        return refuse(format!("enclave '{name}' is not an absolute enclave path"));
    }
    let dir = Path::new(keystore).join("enclaves").join(name.trim_start_matches('/'));
    if !dir.is_dir() {
        return refuse(format!("no enclave '{name}' in the keystore: '{}' is not a directory", dir.display()));
    }
    for f in FILES {
        let path = dir.join(f);
        if !path.is_file() {
            return refuse(format!("enclave '{name}': missing '{}'", path.display()));
        }
    }
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    for f in ["cert.pem", "identity_ca.cert.pem", "permissions_ca.cert.pem"] {
        if let Err(why) = check_validity(&dir.join(f), now) {
            return refuse(format!("enclave '{name}': {why}"));
        }
    }
    Ok(Some(Enclave { name: name.to_string(), dir, strategy }))
}

/// A certificate file that parses and is valid at `now` (since the Unix epoch). RustDDS's
/// authentication does not look at the dates: an expired identity would be accepted.
pub fn check_validity(path: &Path, now: std::time::Duration) -> Result<(), String> {
    use x509_cert::der::DecodePem;
    let pem = std::fs::read(path).map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    let cert = x509_cert::Certificate::from_pem(&pem)
        .map_err(|e| format!("'{}' is not a PEM X.509 certificate: {e}", path.display()))?;
    let v = cert.tbs_certificate().validity();
    let (from, until) = (v.not_before.to_unix_duration(), v.not_after.to_unix_duration());
    if now < from {
        return Err(format!("'{}' is not valid before {}", path.display(), v.not_before));
    }
    if now > until {
        return Err(format!("'{}' expired at {}", path.display(), v.not_after));
    }
    Ok(())
}

/// Which of an enclave's files a DDS Security start-up error is about, by its message (RustDDS
/// names the check, not the file): identity → cert.pem, permissions → permissions.p7s.
pub fn file_of(enclave: &Enclave, error: &str) -> PathBuf {
    let lower = error.to_lowercase();
    let file = if lower.contains("governance") {
        "governance.p7s"
    } else if lower.contains("permission") {
        "permissions.p7s"
    } else if lower.contains("key") {
        "key.pem"
    } else {
        "cert.pem"
    };
    enclave.dir.join(file)
}

/// The DDS context on `domain`, secured when the environment asks for it (see
/// [`crate::security`]): under Enforce every failure is an error naming the enclave's file,
/// under permissive a warning and an unsecured context.
pub(crate) fn secure_context(domain: u16, fqn: &str, enclave: Option<&str>) -> Result<Context, String> {
    // Announced as rmw does ("/" unless --enclave, as rcl), so Jazzy tools show the enclave.
    let plain = || {
        Context::with_options(ros2_client::ContextOptions::new().domain_id(domain).enclave(enclave.unwrap_or("/")))
            .map_err(|e| format!("cannot start DDS on domain {domain}: {e:?}"))
    };
    let env = SecurityEnv::from_process();
    let Some(e) = resolve(&env, enclave, fqn).map_err(|e| e.to_string())? else {
        return plain();
    };
    let options = ros2_client::ContextOptions::new()
        .domain_id(domain)
        .enclave(e.name.as_str())
        .enable_security(&e.dir, String::new());
    match Context::with_options(options) {
        Ok(c) => {
            log::info!("security: enclave '{}' ({})", e.name, e.dir.display());
            Ok(c)
        }
        Err(err) => {
            let file = file_of(&e, &format!("{err:?}"));
            let why = format!("enclave '{}': '{}' refused: {err:?}", e.name, file.display());
            refuse(e.strategy, why).map_err(|e| e.to_string())?;
            plain()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keystore() -> tempdir::Dir {
        let d = tempdir::Dir::new();
        let e = d.path.join("enclaves/arm/joint_servo");
        std::fs::create_dir_all(&e).unwrap();
        for f in FILES {
            std::fs::write(e.join(f), "x").unwrap();
        }
        // Certificates that parse (made with openssl for these tests; the CA's key is not kept).
        for f in ["cert.pem", "identity_ca.cert.pem", "permissions_ca.cert.pem"] {
            std::fs::copy(fixture("valid_until_2126.cert.pem"), e.join(f)).unwrap();
        }
        d
    }

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
    }

    #[test]
    fn an_expired_or_unreadable_certificate_is_refused_naming_the_file() {
        let d = keystore();
        let cert = d.path.join("enclaves/arm/joint_servo/cert.pem");
        std::fs::copy(fixture("expired_2020.cert.pem"), &cert).unwrap();
        let err = resolve(&env("true", "Enforce", &d.path), None, "/arm/joint_servo").unwrap_err().to_string();
        assert!(err.contains("cert.pem' expired at 2020-12-31"), "{err}");
        std::fs::write(&cert, "not a certificate").unwrap();
        let err = resolve(&env("true", "Enforce", &d.path), None, "/arm/joint_servo").unwrap_err().to_string();
        assert!(err.contains("cert.pem' is not a PEM X.509 certificate"), "{err}");
        // The dates themselves: before, inside and after the fixture's validity.
        let valid = fixture("valid_until_2126.cert.pem");
        let at = |y: u64| std::time::Duration::from_secs((y - 1970) * 31_557_600);
        assert!(check_validity(&valid, at(2025)).unwrap_err().contains("not valid before"));
        assert!(check_validity(&valid, at(2100)).is_ok());
        assert!(check_validity(&valid, at(2127)).unwrap_err().contains("expired"));
    }

    mod tempdir {
        pub struct Dir {
            pub path: std::path::PathBuf,
        }
        impl Dir {
            pub fn new() -> Dir {
                static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
                let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let path = std::env::temp_dir().join(format!("suite_security_{}_{n}", std::process::id()));
                let _ = std::fs::remove_dir_all(&path);
                std::fs::create_dir_all(&path).unwrap();
                Dir { path }
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.path);
            }
        }
    }

    fn env(enable: &str, strategy: &str, keystore: &Path) -> SecurityEnv {
        SecurityEnv {
            enable: Some(enable.into()),
            strategy: Some(strategy.into()),
            keystore: Some(keystore.to_string_lossy().into()),
            enclave_override: None,
        }
    }

    #[test]
    fn off_unless_enable_is_exactly_true() {
        let d = keystore();
        for v in ["false", "1", "TRUE", "True", ""] {
            assert_eq!(resolve(&env(v, "Enforce", &d.path), None, "/arm/joint_servo"), Ok(None), "{v}");
        }
        assert_eq!(resolve(&SecurityEnv::default(), None, "/x"), Ok(None));
    }

    #[test]
    fn the_enclave_is_the_override_then_the_argument_then_the_node_name() {
        let d = keystore();
        let e = env("true", "Enforce", &d.path);
        let got = resolve(&e, None, "/arm/joint_servo").unwrap().unwrap();
        assert_eq!((got.name.as_str(), got.strategy), ("/arm/joint_servo", Strategy::Enforce));
        assert_eq!(got.dir, d.path.join("enclaves/arm/joint_servo"));
        assert!(resolve(&e, Some("/arm/joint_servo"), "/other").unwrap().is_some());
        let over = SecurityEnv { enclave_override: Some("/arm/joint_servo".into()), ..e.clone() };
        assert!(resolve(&over, Some("/nope"), "/nope").unwrap().is_some());
    }

    #[test]
    fn enforce_names_what_is_missing_and_permissive_runs_without() {
        let d = keystore();
        let e = env("true", "Enforce", &d.path);
        let err = resolve(&e, None, "/operator").unwrap_err().to_string();
        assert!(err.contains("no enclave '/operator'") && err.contains("Enforce"), "{err}");
        std::fs::remove_file(d.path.join("enclaves/arm/joint_servo/permissions.p7s")).unwrap();
        let err = resolve(&e, None, "/arm/joint_servo").unwrap_err().to_string();
        assert!(err.contains("permissions.p7s"), "{err}");
        let no_keystore = SecurityEnv { keystore: None, ..e.clone() };
        assert!(resolve(&no_keystore, None, "/x").unwrap_err().to_string().contains("ROS_SECURITY_KEYSTORE"));
        assert!(resolve(&e, Some("relative"), "/x").unwrap_err().to_string().contains("not an absolute"));
        // Permissive (anything but exactly "Enforce"): a warning and no security.
        for s in ["Permissive", "enforce", ""] {
            assert_eq!(resolve(&env("true", s, &d.path), None, "/arm/joint_servo"), Ok(None), "{s}");
        }
    }
}
