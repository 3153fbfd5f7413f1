//! The controller host's end: [`Remote`] joins a run listening on a locator and answers each
//! step's input it is sent, until the run says bye. When the supervisor's end vanishes (the
//! link was cut and the run replaced it), it joins again.

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::{Sample, SampleKind};

use crate::io::{Input, Output};
use crate::key::{KEY_ENV, KeyError, RunKey, random};
use crate::listener::{Hello, NO_RUN};
use crate::transport::{self, Side, TransportError, zenoh_error};
use crate::wire::{self, Frame, Kind, SessionId};

/// How long a remote waits for a run to admit it (also after a lost link).
pub const JOIN_TIMEOUT: Duration = Duration::from_secs(30);

/// How often a remote repeats its hello until it is answered.
const HELLO_EVERY: Duration = Duration::from_millis(200);

/// A run on another host: where it listens and its key.
#[derive(Clone, Debug, PartialEq)]
pub struct Remote {
    /// The supervisor host's locator, e.g. `tcp/10.0.0.1:7447`.
    pub locator: String,
    /// The run key it printed.
    pub key: RunKey,
}

/// Why a remote controller stopped.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError<E: std::error::Error + 'static> {
    /// The link failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The key could not be read or made.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// The run refused this controller.
    #[error("the run at {locator} refused this controller: {reason}")]
    Refused {
        /// The locator.
        locator: String,
        /// The run's reason.
        reason: String,
    },
    /// No run answered.
    #[error(
        "no run answered at {locator} within {waited:?} (is `ballbot run --listen {locator}` running, and the address reachable?)"
    )]
    NoAnswer {
        /// The locator.
        locator: String,
        /// How long it waited.
        waited: Duration,
    },
    /// The controller's step failed.
    #[error("controller failed at step {step}: {source}")]
    Step {
        /// The step.
        step: u64,
        /// The controller's error.
        source: E,
    },
}

impl Remote {
    /// `--connect <locator>` with `--key <hex>` or else [`KEY_ENV`].
    pub fn new(locator: &str, key: Option<&str>) -> Result<Self, KeyError> {
        let key = match key {
            Some(text) => RunKey::parse(text)?,
            None => RunKey::from_env()?.ok_or_else(|| {
                KeyError::Malformed(format!("(none: pass --key or set {KEY_ENV})"))
            })?,
        };
        Ok(Self { locator: locator.to_owned(), key })
    }

    /// Joins the run as `describe` (written for `protocol_version`) and answers every input
    /// with `step` until the run says bye; `joined` hears the run id of each join.
    pub fn serve<E: std::error::Error + 'static>(
        &self,
        describe: &str,
        protocol_version: u64,
        mut joined: impl FnMut(&str),
        mut step: impl FnMut(&Input) -> Result<Output, E>,
    ) -> Result<(), RemoteError<E>> {
        let z = transport::open(&self.locator, Side::Connect)?;
        let hello = Hello { protocol_version, describe: describe.to_owned() }.encode();
        loop {
            let joining = Joining::open(&z, self)?;
            let run = joining.welcome(&z, &hello)?;
            joined(&run);
            if joining.answer(&z, &run, &mut step)? == Ended::Bye {
                return Ok(());
            }
        }
    }
}

/// How a joined session ended.
#[derive(Debug, PartialEq)]
enum Ended {
    /// The run said bye.
    Bye,
    /// The supervisor's end vanished: join again.
    Lost,
}

/// One join: a fresh session id, its subscriptions and its publisher.
struct Joining<'r> {
    remote: &'r Remote,
    session: SessionId,
    down: Subscriber<FifoChannelHandler<Sample>>,
    refused: Subscriber<FifoChannelHandler<Sample>>,
    up: Publisher<'static>,
}

impl<'r> Joining<'r> {
    fn open<E: std::error::Error>(
        z: &zenoh::Session,
        remote: &'r Remote,
    ) -> Result<Self, RemoteError<E>> {
        let session: SessionId = random()?;
        let subscribe =
            |key: String| z.declare_subscriber(key).wait().map_err(zenoh_error("subscribing"));
        Ok(Self {
            remote,
            session,
            down: subscribe(transport::down_key(&session))?,
            refused: subscribe(transport::refused_key(&session))?,
            up: transport::publisher(z, transport::up_key(&session))?,
        })
    }

    /// Says hello until the run welcomes this session (its run id) or refuses it.
    fn welcome<E: std::error::Error>(
        &self,
        z: &zenoh::Session,
        hello: &[u8],
    ) -> Result<String, RemoteError<E>> {
        let frame =
            Frame { kind: Kind::Hello, session: self.session, step: 0, payload: hello.to_vec() };
        let sealed = frame.seal(&self.remote.key, NO_RUN);
        let end = Instant::now() + JOIN_TIMEOUT;
        while Instant::now() < end {
            z.put(transport::HELLO_KEY, sealed.clone())
                .wait()
                .map_err(zenoh_error("saying hello"))?;
            if let Some(no) = self.refused.try_recv().map_err(zenoh_error("receiving"))? {
                let reason = String::from_utf8_lossy(&no.payload().to_bytes()).into_owned();
                return Err(RemoteError::Refused { locator: self.remote.locator.clone(), reason });
            }
            let answer = self.down.recv_timeout(HELLO_EVERY).map_err(zenoh_error("receiving"))?;
            if let Some(answer) = answer
                && let Ok(frame) =
                    Frame::open(&answer.payload().to_bytes(), &self.remote.key, NO_RUN)
                && frame.kind == Kind::Welcome
                && frame.session == self.session
            {
                return Ok(String::from_utf8_lossy(&frame.payload).into_owned());
            }
        }
        Err(RemoteError::NoAnswer { locator: self.remote.locator.clone(), waited: JOIN_TIMEOUT })
    }

    /// Answers each input of run `run` until it says bye or the supervisor's end vanishes. An
    /// input of a step not after the last one answered is a replay and is dropped, as is any
    /// message without the run's key.
    fn answer<E: std::error::Error>(
        &self,
        z: &zenoh::Session,
        run: &str,
        step: &mut impl FnMut(&Input) -> Result<Output, E>,
    ) -> Result<Ended, RemoteError<E>> {
        let alive = z
            .liveliness()
            .declare_subscriber(transport::alive_key(&self.session))
            .history(true)
            .wait()
            .map_err(zenoh_error("watching the run's liveliness"))?;
        let mut last: Option<u64> = None;
        loop {
            if let Some(change) = alive.try_recv().map_err(zenoh_error("receiving"))?
                && change.kind() == SampleKind::Delete
            {
                return Ok(Ended::Lost);
            }
            let Some(message) =
                self.down.recv_timeout(HELLO_EVERY).map_err(zenoh_error("receiving"))?
            else {
                continue;
            };
            let Ok(frame) = Frame::open(&message.payload().to_bytes(), &self.remote.key, run)
            else {
                continue;
            };
            match frame.kind {
                Kind::Bye => return Ok(Ended::Bye),
                Kind::Input if last.is_none_or(|l| frame.step > l) => {
                    let Ok(input) = wire::decode_input(&frame.payload) else { continue };
                    let output = step(&input)
                        .map_err(|source| RemoteError::Step { step: frame.step, source })?;
                    last = Some(frame.step);
                    let reply = Frame {
                        kind: Kind::Output,
                        session: self.session,
                        step: frame.step,
                        payload: wire::encode_output(&output),
                    };
                    self.up
                        .put(reply.seal(&self.remote.key, run))
                        .wait()
                        .map_err(zenoh_error("answering"))?;
                }
                _ => {}
            }
        }
    }
}
