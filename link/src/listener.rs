//! The supervisor host's end: [`Listener`] waits on the locator for a remote's hello, checks
//! its key and protocol version, and admits it as a [`Peer`], which carries each step's input
//! to the remote and its output back.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::Sample;

use crate::io::{Input, Output};
use crate::key::RunKey;
use crate::transport::{self, Side, TransportError, zenoh_error};
use crate::wire::{self, Frame, Kind, SessionId, WireError};

/// The run id a hello and a welcome are tagged with: the remote does not know the run yet.
pub(crate) const NO_RUN: &str = "";

/// Why a remote could not be admitted, or a step not carried.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The link failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No remote joined in time.
    #[error("no remote controller joined at {locator} within {waited:?}")]
    NoRemote {
        /// The locator listened on.
        locator: String,
        /// How long it waited.
        waited: Duration,
    },
    /// The remote did not answer a step in time (the link is cut or the remote is slow).
    #[error("the remote controller did not answer step {step} within {waited:?}")]
    Late {
        /// The step.
        step: u64,
        /// How long it waited.
        waited: Duration,
    },
}

/// A hello the listener refused, and why (for the supervisor's log).
#[derive(Debug)]
pub struct Refusal {
    /// The remote's session, hex.
    pub session: String,
    /// Who the remote says it is (not authenticated when the key is wrong).
    pub claimed: String,
    /// Why.
    pub reason: String,
}

/// Listens on a locator for remote controllers of run `run`.
pub struct Listener {
    session: zenoh::Session,
    hellos: Subscriber<FifoChannelHandler<Sample>>,
    key: RunKey,
    run: String,
    locator: String,
    protocol_version: u64,
}

impl Listener {
    /// Listens on `locator` for remotes of run `run` that hold `key` and speak
    /// `protocol_version`.
    pub fn open(
        locator: &str,
        key: RunKey,
        run: &str,
        protocol_version: u64,
    ) -> Result<Self, LinkError> {
        let session = transport::open(locator, Side::Listen)?;
        let hellos = session
            .declare_subscriber(transport::HELLO_KEY)
            .wait()
            .map_err(zenoh_error("subscribing to hellos"))?;
        Ok(Self {
            session,
            hellos,
            key,
            run: run.to_owned(),
            locator: locator.to_owned(),
            protocol_version,
        })
    }

    /// Waits up to `timeout` for a remote with the run's key and protocol version; refuses
    /// every other one (telling it why, and `refused` here).
    pub fn accept(
        &self,
        timeout: Duration,
        mut refused: impl FnMut(&Refusal),
    ) -> Result<Peer, LinkError> {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let hello = self.hellos.recv_timeout(left).map_err(zenoh_error("receiving a hello"))?;
            let Some(hello) = hello else {
                return Err(LinkError::NoRemote { locator: self.locator.clone(), waited: timeout });
            };
            match self.admit(&hello.payload().to_bytes()) {
                Ok(Some(peer)) => return Ok(peer),
                Ok(None) => {}
                Err(refusal) => {
                    if let Ok(session) = claimed_session(&hello.payload().to_bytes()) {
                        self.session
                            .put(transport::refused_key(&session), refusal.reason.clone())
                            .wait()
                            .map_err(zenoh_error("refusing a remote"))?;
                    }
                    refused(&refusal);
                }
            }
        }
    }

    /// The peer of hello `bytes`; `None` for one that is not a hello at all.
    fn admit(&self, bytes: &[u8]) -> Result<Option<Peer>, Refusal> {
        let refusal = |reason: String| Refusal {
            session: claimed_session(bytes).map(|s| transport::session_hex(&s)).unwrap_or_default(),
            claimed: claimed_description(bytes),
            reason,
        };
        let frame = match Frame::open(bytes, &self.key, NO_RUN) {
            Ok(frame) if frame.kind == Kind::Hello => frame,
            Ok(_) | Err(WireError::Malformed(_)) => return Ok(None),
            Err(WireError::BadKey) => {
                return Err(refusal("the run key was refused: the hello does not carry this run's key (give the key `ballbot run --listen` printed, with --key or BALLBOT_RUN_KEY)".into()));
            }
        };
        let hello =
            Hello::decode(&frame.payload).ok_or_else(|| refusal("a malformed hello".into()))?;
        if hello.protocol_version != self.protocol_version {
            return Err(refusal(format!(
                "the remote speaks protocol version {}, this run {}",
                hello.protocol_version, self.protocol_version
            )));
        }
        Peer::open(self, frame.session, hello.describe)
            .map(Some)
            .map_err(|e| refusal(e.to_string()))
    }
}

/// The session id of a hello, read without checking its tag (to address a refusal).
fn claimed_session(bytes: &[u8]) -> Result<SessionId, WireError> {
    bytes
        .get(1..=wire::SESSION_BYTES)
        .and_then(|s| s.try_into().ok())
        .ok_or(WireError::Malformed("short"))
}

/// The description of a hello, read without checking its tag.
fn claimed_description(bytes: &[u8]) -> String {
    let body = bytes.get(1 + wire::SESSION_BYTES + 8..bytes.len().saturating_sub(32));
    body.and_then(Hello::decode).map(|h| h.describe).unwrap_or_default()
}

/// A remote's join request.
pub(crate) struct Hello {
    /// The protocol version its controller was written for.
    pub protocol_version: u64,
    /// What it is, for `ballbot ps`.
    pub describe: String,
}

impl Hello {
    pub(crate) fn encode(&self) -> Vec<u8> {
        let mut bytes = self.protocol_version.to_le_bytes().to_vec();
        bytes.extend_from_slice(self.describe.as_bytes());
        bytes
    }

    fn decode(payload: &[u8]) -> Option<Self> {
        let (version, describe) = payload.split_at_checked(8)?;
        Some(Self {
            protocol_version: u64::from_le_bytes(version.try_into().ok()?),
            describe: String::from_utf8_lossy(describe).into_owned(),
        })
    }
}

/// An admitted remote controller.
pub struct Peer {
    key: RunKey,
    run: String,
    session: SessionId,
    /// What the remote says it is (authenticated by the key).
    pub describe: String,
    down: Publisher<'static>,
    up: Subscriber<FifoChannelHandler<Sample>>,
    /// Held while this end is alive: the remote sees it vanish when the link or this process
    /// ends, and rejoins.
    _alive: LivelinessToken,
}

impl Peer {
    fn open(listener: &Listener, session: SessionId, describe: String) -> Result<Self, LinkError> {
        let z = &listener.session;
        let up = z
            .declare_subscriber(transport::up_key(&session))
            .wait()
            .map_err(zenoh_error("subscribing to outputs"))?;
        let alive = z
            .liveliness()
            .declare_token(transport::alive_key(&session))
            .wait()
            .map_err(zenoh_error("declaring liveliness"))?;
        let peer = Self {
            key: listener.key.clone(),
            run: listener.run.clone(),
            session,
            describe,
            down: transport::publisher(z, transport::down_key(&session))?,
            up,
            _alive: alive,
        };
        let welcome =
            Frame { kind: Kind::Welcome, session, step: 0, payload: peer.run.clone().into_bytes() };
        peer.send(welcome.seal(&peer.key, NO_RUN))?;
        Ok(peer)
    }

    fn send(&self, bytes: Vec<u8>) -> Result<(), LinkError> {
        self.down.put(bytes).wait().map_err(zenoh_error("sending"))?;
        Ok(())
    }

    /// The remote's output of `input`'s step, waiting up to `patience`; replies of other
    /// steps and messages without the key are dropped.
    pub fn step(&mut self, input: &Input, patience: Duration) -> Result<Output, LinkError> {
        let frame = Frame {
            kind: Kind::Input,
            session: self.session,
            step: input.step,
            payload: wire::encode_input(input),
        };
        self.send(frame.seal(&self.key, &self.run))?;
        let end = Instant::now() + patience;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let reply = self.up.recv_timeout(left).map_err(zenoh_error("receiving an output"))?;
            let Some(reply) = reply else {
                return Err(LinkError::Late { step: input.step, waited: patience });
            };
            let Ok(frame) = Frame::open(&reply.payload().to_bytes(), &self.key, &self.run) else {
                continue;
            };
            if frame.kind == Kind::Output
                && frame.session == self.session
                && frame.step == input.step
                && let Ok(output) = wire::decode_output(&frame.payload)
            {
                return Ok(output);
            }
        }
    }

    /// Tells the remote the run is over for it.
    pub fn bye(&self) -> Result<(), LinkError> {
        let frame = Frame { kind: Kind::Bye, session: self.session, step: 0, payload: Vec::new() };
        self.send(frame.seal(&self.key, &self.run))
    }
}
