//! `ballbot remote-proxy --gate <socket> [--run <run-id>]`: one remote controller as a local
//! one. It asks the run's [gate](super::gate) for a remote, joins the run as the controller
//! the supervisor started (`[controller] remote = true`) or attached as a standby (`--run`),
//! and forwards each step's input to the gate, which carries it to its remote, and the
//! remote's output back. Its own process, hence its own instance: the supervisor judges and
//! kills it as any controller, and the gate's other remotes do not notice.

use std::os::unix::net::UnixStream;
use std::path::PathBuf;

use anyhow::{Context, Result};
use protocol::{Controller, Input, Join, Output, serve};

use super::relay;

/// Arguments of `ballbot remote-proxy`.
#[derive(Debug, clap::Args)]
pub struct RemoteProxyArgs {
    /// The run's gate (the Unix socket `ballbot run --listen` opened).
    #[arg(long, value_name = "SOCKET")]
    pub gate: PathBuf,
    /// Attach the remote to this live run as a standby controller; without it, the proxy is the
    /// controller the supervisor started (`[controller] remote = true`).
    #[arg(long, value_name = "RUN-ID")]
    pub run: Option<String>,
}

/// Runs the proxy until the run is over for it (at once if the run ends before a remote is
/// handed to it).
pub fn run(args: &RemoteProxyArgs) -> Result<()> {
    let gate = &args.gate;
    let mut stream = UnixStream::connect(gate)
        .with_context(|| format!("connecting to the run's gate {}", gate.display()))?;
    let role = if args.run.is_some() { relay::STANDBY } else { relay::FIRST };
    relay::send(&mut stream, role, &[])?;
    let Ok((relay::DESCRIBE, describe)) = relay::receive(&mut stream) else {
        return Ok(());
    };
    let describe = String::from_utf8_lossy(&describe).into_owned();
    let join = match &args.run {
        Some(run) => Join::attach(run, &describe)?,
        None => Join::from_env(&describe)?,
    };
    let mut forward = Forward { gate: stream };
    serve(&mut forward, &join)?;
    // Served to the end (not lost): the remote is told the run is over for it.
    relay::send(&mut forward.gate, relay::BYE, &[])?;
    Ok(())
}

/// Why a step could not be forwarded.
#[derive(Debug, thiserror::Error)]
pub enum ForwardError {
    /// The gate is gone (the run ended).
    #[error("the run's gate: {0}")]
    Gate(#[from] std::io::Error),
    /// The gate could not carry the step (the link is cut, the remote slow or gone).
    #[error("{0}")]
    Link(String),
}

/// The remote controller, as a local one.
struct Forward {
    gate: UnixStream,
}

impl Controller for Forward {
    type Error = ForwardError;

    fn step(&mut self, input: &Input) -> Result<Output, ForwardError> {
        relay::send(&mut self.gate, relay::INPUT, &link::wire::encode_input(input))?;
        match relay::receive(&mut self.gate)? {
            (relay::OUTPUT, bytes) => link::wire::decode_output(&bytes)
                .map_err(|e| ForwardError::Link(format!("the remote's output: {e}"))),
            (_, reason) => Err(ForwardError::Link(String::from_utf8_lossy(&reason).into_owned())),
        }
    }
}
