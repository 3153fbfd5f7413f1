//! A remote controller's proxy on the supervisor's host: `ballbot run --listen <locator>`
//! starts `ballbot remote-proxy --listen <locator>` as the run's controller process. It waits
//! for a remote controller with the run key (crate `link`), then joins the run as any local
//! controller does (same trust rules, shown by `ballbot ps` as `remote: ... via <locator>`)
//! and forwards each step's input to the remote and its output back. A remote that misses the
//! step deadline is the supervisor's business (fallback or hold, then a restart of this proxy,
//! to which the remote rejoins).

use std::time::Duration;

use anyhow::{Context, Result};
use link::{LinkError, Listener, Peer, RunKey};
use protocol::{Controller, Input, Join, Output, PROTOCOL_VERSION, RUN_ENV, serve};

/// How long the proxy waits for a remote to join (the supervisor's start-up deadline ends it
/// earlier).
const ACCEPT_TIMEOUT: Duration = Duration::from_secs(600);

/// How long the proxy waits for the remote's answer to a step before it gives the link up
/// (the supervisor's step deadline has long decided the step by then).
const PATIENCE: Duration = Duration::from_secs(1);

/// Arguments of `ballbot remote-proxy`.
#[derive(Debug, clap::Args)]
pub struct RemoteProxyArgs {
    /// The locator to listen on for the remote controller (e.g. tcp/10.0.0.1:7447).
    #[arg(long, value_name = "LOCATOR")]
    pub listen: String,
}

/// The run key of `ballbot run --listen`: [`link::KEY_ENV`] if set, else a fresh one.
pub fn run_key() -> Result<RunKey> {
    Ok(match RunKey::from_env()? {
        Some(key) => key,
        None => RunKey::generate()?,
    })
}

/// Runs the proxy until the run is over for it.
pub fn run(args: &RemoteProxyArgs) -> Result<()> {
    let key = RunKey::from_env()?
        .with_context(|| format!("remote-proxy needs the run key in {}", link::KEY_ENV))?;
    let run = std::env::var(RUN_ENV).with_context(|| {
        format!("remote-proxy is started by `ballbot run --listen` ({RUN_ENV} unset)")
    })?;
    let listener = Listener::open(&args.listen, key, &run, PROTOCOL_VERSION)?;
    eprintln!("ballbot: run {run} waits for a remote controller at {}", args.listen);
    let peer = listener.accept(ACCEPT_TIMEOUT, |refusal| {
        eprintln!(
            "ballbot: refused a remote controller at {} (session {}, says it is {:?}): {}",
            args.listen, refusal.session, refusal.claimed, refusal.reason
        );
    })?;
    eprintln!("ballbot: remote controller {:?} joined at {}", peer.describe, args.listen);
    let join = Join::from_env(&format!("remote: {} via {}", peer.describe, args.listen))?;
    let mut forward = Forward { peer };
    let served = serve(&mut forward, &join);
    forward.peer.bye()?;
    served?;
    Ok(())
}

/// The remote controller, as a local one.
struct Forward {
    peer: Peer,
}

impl Controller for Forward {
    type Error = LinkError;

    fn step(&mut self, input: &Input) -> Result<Output, LinkError> {
        self.peer.step(input, PATIENCE)
    }
}
