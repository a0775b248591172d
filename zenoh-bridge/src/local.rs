//! The default local deployment (SECURITY.md § Deployments): the server listens on a
//! Unix-domain socket in a directory that only its user may enter (mode 0700), so that the
//! operating system is the access control: a process of another user can neither connect
//! (and so neither sniff nor open sessions) nor bind the socket while the server is down.
//! Servers create that directory or refuse one that others could enter; clients refuse a
//! `unixsock-stream/` endpoint whose directory is not private to their own user, with
//! [`Untrusted`], before connecting.

use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};

/// Zenoh's locator scheme of Unix-domain stream sockets.
pub const UNIXSOCK: &str = "unixsock-stream/";
/// Name of the socket file in the private directory.
pub const SOCKET_NAME: &str = "clutch.sock";

/// Why a socket's directory is not private to this process's user.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("endpoint `{endpoint}` is not private to this user: {reason} (SECURITY.md § Deployments)")]
pub struct Untrusted {
    /// The endpoint.
    pub endpoint: String,
    /// What is wrong with its directory.
    pub reason: String,
}

/// The private directory of the default deployment: `$XDG_RUNTIME_DIR/clutch-env` when the
/// variable is set (a directory of the user's own, 0700 by the login manager), else
/// `/tmp/clutch-env-<uid>`.
pub fn default_dir() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").filter(|d| !d.is_empty()) {
        Some(d) => Path::new(&d).join("clutch-env"),
        None => PathBuf::from(format!("/tmp/clutch-env-{}", euid())),
    }
}

/// The endpoint of a socket in directory `dir`: `unixsock-stream/<dir>/clutch.sock`.
pub fn endpoint_in(dir: &Path) -> String {
    format!("{UNIXSOCK}{}", dir.join(SOCKET_NAME).display())
}

/// The endpoint of the default deployment, [`endpoint_in`] of [`default_dir`].
pub fn default_endpoint() -> String {
    endpoint_in(&default_dir())
}

fn euid() -> u32 {
    // SAFETY: `geteuid` has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The socket path of a `unixsock-stream/` endpoint (`None` for other schemes); Zenoh's
/// `?`/`#` suffixes (metadata, configuration) are not part of it.
pub fn socket_path(endpoint: &str) -> Option<&Path> {
    let rest = endpoint.strip_prefix(UNIXSOCK)?;
    Some(Path::new(rest.split(['?', '#']).next().unwrap_or(rest)))
}

/// Checks that the directory of a `unixsock-stream/` endpoint is private to this user:
/// owned by the effective uid, no access for group or others. Other schemes pass, and so
/// does a directory that does not exist (nothing listens there: connecting fails).
pub fn check_private(endpoint: &str) -> Result<(), Untrusted> {
    let Some(path) = socket_path(endpoint) else {
        return Ok(());
    };
    let untrusted = |reason: String| Untrusted {
        endpoint: endpoint.to_string(),
        reason,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .ok_or_else(|| untrusted("the socket path names no directory".into()))?;
    let meta = match std::fs::metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        other => other.map_err(|e| untrusted(format!("directory {}: {e}", dir.display())))?,
    };
    if !meta.is_dir() {
        return Err(untrusted(format!("{} is not a directory", dir.display())));
    }
    let me = euid();
    if meta.uid() != me {
        return Err(untrusted(format!(
            "directory {} is owned by uid {}, not by this user (uid {me})",
            dir.display(),
            meta.uid()
        )));
    }
    let mode = meta.mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(untrusted(format!(
            "directory {} has mode {mode:03o}: group or others may enter it (want 700)",
            dir.display()
        )));
    }
    Ok(())
}

/// For a server listening on `endpoint`: creates its socket's directory with mode 0700 if
/// it does not exist, then [`check_private`].
pub fn prepare_listen(endpoint: &str) -> Result<(), Untrusted> {
    if let Some(dir) = socket_path(endpoint).and_then(Path::parent) {
        if !dir.as_os_str().is_empty() && !dir.exists() {
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(dir)
                .map_err(|e| Untrusted {
                    endpoint: endpoint.to_string(),
                    reason: format!("cannot create directory {}: {e}", dir.display()),
                })?;
        }
    }
    check_private(endpoint)
}

/// The endpoints of a Zenoh configuration at `key` (`listen/endpoints`, `connect/endpoints`).
/// Zenoh accepts a list, or an object of lists per mode.
pub fn config_endpoints(config: &zenoh::Config, key: &str) -> Vec<String> {
    let Ok(json) = config.get_json(key) else {
        return Vec::new();
    };
    let value: serde_json::Value = serde_json::from_str(&json).unwrap_or_default();
    let mut out = Vec::new();
    let mut collect = |v: &serde_json::Value| {
        if let Some(list) = v.as_array() {
            out.extend(list.iter().filter_map(|e| e.as_str().map(String::from)));
        }
    };
    match &value {
        serde_json::Value::Object(per_mode) => per_mode.values().for_each(&mut collect),
        other => collect(other),
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_private_directory_passes_and_an_open_one_is_refused_by_name() {
        let base = std::env::temp_dir().join(format!("clutch-local-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let dir = base.join("private");
        let ep = endpoint_in(&dir);
        prepare_listen(&ep).unwrap();
        let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        check_private(&ep).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let e = check_private(&ep).unwrap_err();
        assert!(e.reason.contains("mode 755"), "{e}");
        assert!(check_private(&endpoint_in(&base.join("missing"))).is_ok());
        std::fs::write(base.join("file"), b"").unwrap();
        assert!(check_private(&endpoint_in(&base.join("file"))).is_err());
        assert!(check_private("tcp/127.0.0.1:7447").is_ok());
        assert_eq!(
            socket_path("unixsock-stream/a/b.sock?x=1"),
            Some(Path::new("a/b.sock"))
        );
        let _ = std::fs::remove_dir_all(&base);
    }
}
