//! The zenoh session of each end and the key expressions of a remote's session. Peer mode over
//! TCP to the one locator given, with multicast scouting and gossip off: the two ends meet only
//! where the user says.

use std::str::FromStr;
use std::time::Duration;

use zenoh::Wait;
use zenoh::config::EndPoint;
use zenoh::qos::{CongestionControl, Priority};

use crate::wire::SessionId;

/// The key of the hellos of every remote.
pub const HELLO_KEY: &str = "ballbot/link/hello";

/// How long a link may stay silent before zenoh declares it lost (the remote then rejoins).
pub const LEASE: Duration = Duration::from_secs(2);

/// Why the link could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The locator is not a zenoh endpoint.
    #[error("{locator:?} is not a zenoh locator like tcp/10.0.0.1:7447: {reason}")]
    Locator {
        /// As given.
        locator: String,
        /// zenoh's reason.
        reason: String,
    },
    /// zenoh failed.
    #[error("zenoh ({what}): {reason}")]
    Zenoh {
        /// What was being done.
        what: &'static str,
        /// zenoh's reason.
        reason: String,
    },
}

/// A zenoh error of `what`.
pub(crate) fn zenoh_error(what: &'static str) -> impl FnOnce(zenoh::Error) -> TransportError {
    move |e| TransportError::Zenoh { what, reason: e.to_string() }
}

/// Which side of the connection a session is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Side {
    /// The supervisor's host: listens on the locator.
    Listen,
    /// The controller's host: connects to it (retrying until it answers).
    Connect,
}

/// A session that listens on or connects to `locator`.
pub(crate) fn open(locator: &str, side: Side) -> Result<zenoh::Session, TransportError> {
    let endpoint = EndPoint::from_str(locator).map_err(|e| TransportError::Locator {
        locator: locator.to_owned(),
        reason: e.to_string(),
    })?;
    let endpoints = format!("[{:?}]", endpoint.to_string());
    let mut config = zenoh::Config::default();
    let settings: [(&str, &str); 6] = [
        ("mode", "\"peer\""),
        ("scouting/multicast/enabled", "false"),
        ("scouting/gossip/enabled", "false"),
        ("transport/link/tx/lease", &LEASE.as_millis().to_string()),
        (
            if matches!(side, Side::Listen) { "listen/endpoints" } else { "connect/endpoints" },
            &endpoints,
        ),
        (if matches!(side, Side::Listen) { "connect/endpoints" } else { "listen/endpoints" }, "[]"),
    ];
    for (key, value) in settings {
        config.insert_json5(key, value).map_err(zenoh_error("configuration"))?;
    }
    zenoh::open(config).wait().map_err(zenoh_error("opening the session"))
}

/// A publisher for the lockstep: sent at once, dropped rather than queued when the link is
/// congested (a late step is the deadline's business, not the link's).
pub(crate) fn publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, TransportError> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(zenoh_error("declaring a publisher"))
}

/// Hex of a session id, for key expressions and messages.
pub fn session_hex(session: &SessionId) -> String {
    crate::key::hex(session)
}

/// Key of what the supervisor's host sends to session `s` (welcome, inputs, bye).
pub(crate) fn down_key(s: &SessionId) -> String {
    format!("ballbot/link/{}/down", session_hex(s))
}

/// Key of what session `s` sends back (outputs).
pub(crate) fn up_key(s: &SessionId) -> String {
    format!("ballbot/link/{}/up", session_hex(s))
}

/// Key of a refusal of session `s` (not authenticated: the remote may not hold the key).
pub(crate) fn refused_key(s: &SessionId) -> String {
    format!("ballbot/link/{}/refused", session_hex(s))
}

/// Key of the supervisor host's liveliness token for session `s`: gone, the remote rejoins.
pub(crate) fn alive_key(s: &SessionId) -> String {
    format!("ballbot/link/{}/alive", session_hex(s))
}
