//! Zenoh session configurations. Safe by default: loopback only, no
//! multicast scouting, robots and the world as clients of one router (a
//! peer mesh of N robots grows as N squared). A Zenoh JSON5 config file
//! replaces the defaults, to point the robots at a real router.

use std::path::Path;
use zenoh::Config;

/// Why a session could not be configured or opened.
#[derive(Debug, thiserror::Error)]
#[error("zenoh: {0}")]
pub struct SessionError(pub String);

fn set(c: &mut Config, key: &str, json5: &str) -> Result<(), SessionError> {
    c.insert_json5(key, json5)
        .map_err(|e| SessionError(format!("config key {key}: {e}")))
}

/// A client of the router at `endpoint` (e.g. `tcp/127.0.0.1:7447`).
pub fn client(endpoint: &str) -> Result<Config, SessionError> {
    let mut c = Config::default();
    set(&mut c, "mode", "\"client\"")?;
    set(&mut c, "connect/endpoints", &json_list(endpoint))?;
    set(&mut c, "listen/endpoints", "[]")?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    Ok(c)
}

/// A router listening on `endpoint` only.
pub fn router(endpoint: &str) -> Result<Config, SessionError> {
    let mut c = Config::default();
    set(&mut c, "mode", "\"router\"")?;
    set(&mut c, "listen/endpoints", &json_list(endpoint))?;
    set(&mut c, "connect/endpoints", "[]")?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    Ok(c)
}

/// A user's Zenoh config file (JSON5), as is.
pub fn from_file(path: &Path) -> Result<Config, SessionError> {
    Config::from_file(path).map_err(|e| SessionError(format!("{}: {e}", path.display())))
}

/// Only loopback endpoints, unless the user gave a config file.
pub fn check_loopback(endpoint: &str) -> Result<(), SessionError> {
    let host = endpoint
        .split_once('/')
        .map(|(_, rest)| rest)
        .and_then(|rest| rest.rsplit_once(':'))
        .map(|(h, _)| h);
    match host {
        Some("127.0.0.1" | "[::1]" | "localhost") => Ok(()),
        _ => Err(SessionError(format!(
            "endpoint {endpoint:?} is not on loopback; give --zenoh-config FILE to use another"
        ))),
    }
}

fn json_list(endpoint: &str) -> String {
    serde_json::to_string(&[endpoint]).unwrap_or_default()
}

/// Opens a session.
pub fn open(config: Config) -> Result<zenoh::Session, SessionError> {
    use zenoh::Wait;
    zenoh::open(config)
        .wait()
        .map_err(|e| SessionError(e.to_string()))
}

/// Opens a session, trying again every `every` until `within` has passed:
/// a router that is not listening yet, or is busy accepting hundreds of
/// robots, turns clients away for a moment. The last error if none took.
pub fn open_retrying(
    config: Config,
    within: std::time::Duration,
    every: std::time::Duration,
) -> Result<zenoh::Session, SessionError> {
    let deadline = std::time::Instant::now() + within;
    loop {
        match open(config.clone()) {
            Ok(s) => return Ok(s),
            Err(e) if std::time::Instant::now() >= deadline => return Err(e),
            Err(_) => std::thread::sleep(every),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_stay_on_loopback() {
        assert!(check_loopback("tcp/127.0.0.1:7447").is_ok());
        assert!(check_loopback("tcp/0.0.0.0:7447").is_err());
        assert!(check_loopback("tcp/192.168.1.5:7447").is_err());
        assert!(check_loopback("nonsense").is_err());
        for c in [client("tcp/127.0.0.1:7447"), router("tcp/127.0.0.1:7447")] {
            let c = c.unwrap();
            assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        }
    }
}
