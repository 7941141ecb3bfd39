//! Every frame on a run's keys is sealed: the run's secret (32 random
//! bytes, one per run) keys an HMAC-SHA256 over the key expression and the
//! frame's bytes, and each frame carries its sender's counter, which only
//! goes up. A receiver acts on a frame only if its tag is right (so only a
//! holder of the secret can have written it, for that very key) and its
//! counter is above the last one it took on that key (so a frame copied
//! off the wire and sent again is dropped). Forged and replayed frames are
//! counted, never acted on.
//!
//! The secret lives in a file readable by its owner only (mode 0600,
//! checked on load, as ssh checks its keys); `launch` makes a fresh one per
//! run in a private folder and hands its children the path, never the
//! secret itself.

use crate::frame::{Frame, FrameError};
use hmac::{Hmac, Mac};
use sha2::Sha256;
use std::collections::HashMap;
use std::io::Write;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::Path;

/// Bytes of the tag at the end of every sealed frame.
pub const TAG_LEN: usize = 32;

/// Bytes of a run's secret.
pub const SECRET_LEN: usize = 32;

/// A run's secret.
#[derive(Clone)]
pub struct Secret([u8; SECRET_LEN]);

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Secret(..)")
    }
}

/// Why a secret could not be made, written or read.
#[derive(Debug, thiserror::Error)]
#[error("secret file {path}: {why}")]
pub struct SecretError {
    /// The file.
    pub path: String,
    /// What is wrong with it.
    pub why: String,
}

impl Secret {
    /// A fresh secret from the operating system's random source.
    pub fn generate() -> Result<Secret, String> {
        let mut b = [0u8; SECRET_LEN];
        getrandom::getrandom(&mut b).map_err(|e| format!("no random source: {e}"))?;
        Ok(Secret(b))
    }

    /// A secret of these bytes (tests; a real run uses [`Secret::load`]).
    pub fn from_bytes(b: [u8; SECRET_LEN]) -> Secret {
        Secret(b)
    }

    /// Writes a fresh secret to `path`, which must not exist yet, readable
    /// and writable by the owner only.
    pub fn create(path: &Path) -> Result<Secret, SecretError> {
        let err = |why: String| SecretError {
            path: path.display().to_string(),
            why,
        };
        let s = Secret::generate().map_err(err)?;
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(path)
            .map_err(|e| err(e.to_string()))?;
        // The mode given to open is masked by the umask; 0600 is what the
        // owner gets at most, and never more than that for anyone else.
        f.set_permissions(std::fs::Permissions::from_mode(0o600))
            .map_err(|e| err(e.to_string()))?;
        writeln!(f, "{}", hex(&s.0)).map_err(|e| err(e.to_string()))?;
        Ok(s)
    }

    /// Reads the secret at `path`: 64 hexadecimal digits, in a plain file
    /// of this user's that nobody else may read or write.
    pub fn load(path: &Path) -> Result<Secret, SecretError> {
        let err = |why: String| SecretError {
            path: path.display().to_string(),
            why,
        };
        let meta = std::fs::symlink_metadata(path).map_err(|e| err(e.to_string()))?;
        if !meta.file_type().is_file() {
            return Err(err("not a plain file".into()));
        }
        // SAFETY: geteuid has no preconditions and cannot fail.
        let me = unsafe { libc::geteuid() };
        if meta.uid() != me {
            return Err(err(format!(
                "owned by user {}, not by this user ({me})",
                meta.uid()
            )));
        }
        let mode = meta.mode() & 0o777;
        if mode & 0o077 != 0 {
            return Err(err(format!(
                "other users may read or write it (mode {mode:o}): chmod 600 it"
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let digits = text.trim();
        let bytes = unhex(digits)
            .filter(|b| b.len() == SECRET_LEN)
            .ok_or_else(|| {
                err(format!(
                    "expected {} hexadecimal digits (as `swarmform secret` writes)",
                    2 * SECRET_LEN
                ))
            })?;
        let mut b = [0u8; SECRET_LEN];
        b.copy_from_slice(&bytes);
        Ok(Secret(b))
    }

    fn mac(&self, key: &str, body: &[u8]) -> Hmac<Sha256> {
        // HMAC takes a key of any length: this cannot fail.
        let mut m = <Hmac<Sha256> as Mac>::new_from_slice(&self.0)
            .unwrap_or_else(|_| unreachable!("HMAC accepts any key length"));
        m.update(&(key.len() as u64).to_le_bytes());
        m.update(key.as_bytes());
        m.update(body);
        m
    }
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) || !s.is_ascii() {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).ok())
        .collect()
}

/// What a link dropped, by why.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Dropped {
    /// Frames whose tag was wrong or missing: not written with this run's
    /// secret for this key.
    pub forged: u64,
    /// Genuine frames seen before (their counter was not above the last
    /// one taken on their key).
    pub replayed: u64,
}

/// One process's end of a run's keys: it seals what it sends and opens
/// what it receives.
#[derive(Debug, Clone)]
pub struct Link {
    run: String,
    secret: Secret,
    /// The counter of the last frame sealed.
    sent: u64,
    /// The counter of the last frame taken, by key.
    seen: HashMap<String, u64>,
    /// What it dropped.
    pub dropped: Dropped,
}

impl Link {
    /// A link of run `run`, keyed by `secret`.
    pub fn new(run: &str, secret: Secret) -> Link {
        Link {
            run: run.to_string(),
            secret,
            sent: 0,
            seen: HashMap::new(),
            dropped: Dropped::default(),
        }
    }

    /// The run id.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// The bytes to put on `key` for `frame`: the frame with the next
    /// counter, then its tag.
    pub fn seal(&mut self, key: &str, frame: &Frame) -> Vec<u8> {
        self.sent += 1;
        let mut bytes = frame.encode(&self.run, self.sent);
        let tag = self.secret.mac(key, &bytes).finalize().into_bytes();
        bytes.extend_from_slice(&tag);
        bytes
    }

    /// The frame in `bytes`, received on `key`, if it is genuine, new and
    /// of this run. The tag is checked first (in constant time), so
    /// nothing of a forged frame is even parsed.
    pub fn open(&mut self, key: &str, bytes: &[u8]) -> Result<Frame, FrameError> {
        let Some(split) = bytes.len().checked_sub(TAG_LEN) else {
            self.dropped.forged += 1;
            return Err(FrameError::Forged);
        };
        let (body, tag) = bytes.split_at(split);
        if self.secret.mac(key, body).verify_slice(tag).is_err() {
            self.dropped.forged += 1;
            return Err(FrameError::Forged);
        }
        let (n, frame) = Frame::decode(body, &self.run)?;
        let last = self.seen.get(key).copied().unwrap_or(0);
        if n <= last {
            self.dropped.replayed += 1;
            return Err(FrameError::Replayed { n, last });
        }
        self.seen.insert(key.to_string(), n);
        Ok(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(b: u8) -> Link {
        Link::new("r1", Secret::from_bytes([b; SECRET_LEN]))
    }

    #[test]
    fn a_sealed_frame_opens_once_on_its_own_key_only() {
        let (mut a, mut b) = (link(7), link(7));
        let stop = Frame::Stop {
            reason: "done".into(),
        };
        let bytes = a.seal("swarm/r1/control", &stop);
        assert_eq!(b.open("swarm/r1/control", &bytes), Ok(stop.clone()));
        // The same bytes again: replayed.
        assert!(matches!(
            b.open("swarm/r1/control", &bytes),
            Err(FrameError::Replayed { n: 1, last: 1 })
        ));
        // On another key: the tag covers the key.
        assert_eq!(
            b.open("swarm/r1/robot/0/sensors", &bytes),
            Err(FrameError::Forged)
        );
        // With another secret, or any byte changed: forged.
        let later = a.seal("swarm/r1/control", &stop);
        assert_eq!(
            link(8).open("swarm/r1/control", &later),
            Err(FrameError::Forged)
        );
        for i in [0, later.len() / 2, later.len() - 1] {
            let mut bad = later.clone();
            bad[i] ^= 1;
            assert_eq!(b.open("swarm/r1/control", &bad), Err(FrameError::Forged));
        }
        assert_eq!(
            b.open("swarm/r1/control", b"short"),
            Err(FrameError::Forged)
        );
        assert_eq!(
            b.dropped,
            Dropped {
                forged: 5,
                replayed: 1
            }
        );
        // The genuine later frame still opens.
        assert_eq!(b.open("swarm/r1/control", &later), Ok(stop));
    }

    #[test]
    fn a_frame_of_an_unsealed_wire_is_forged() {
        let stop = Frame::Stop { reason: "x".into() };
        let plain = stop.encode("r1", 1);
        assert_eq!(
            link(1).open("swarm/r1/control", &plain),
            Err(FrameError::Forged)
        );
    }

    #[test]
    fn secret_files_are_owner_only() {
        let dir = std::env::temp_dir().join(format!("swarmform-seal-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("secret");
        let s = Secret::create(&p).unwrap();
        let mode = std::fs::metadata(&p).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(Secret::load(&p).unwrap().0, s.0);
        // Never overwritten.
        assert!(Secret::create(&p).is_err());
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Secret::load(&p).unwrap_err().to_string();
        assert!(e.contains("mode 644") && e.contains("chmod 600"), "{e}");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::write(&p, "not hex\n").unwrap();
        let e = Secret::load(&p).unwrap_err().to_string();
        assert!(e.contains("64 hexadecimal digits"), "{e}");
        let link = dir.join("link");
        std::os::unix::fs::symlink(&p, &link).unwrap();
        assert!(Secret::load(&link)
            .unwrap_err()
            .to_string()
            .contains("not a plain file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
