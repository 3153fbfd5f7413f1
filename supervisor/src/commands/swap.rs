//! `ballbot swap <run-id> --controller <law>`: asks a live run's supervisor, from another
//! terminal, to hot-swap its controller process, and waits until the new one is active.
//!
//! The request is a [`ControlRequest`] on the run's `control` topic; the supervisor answers with
//! an `Info` event addressed to this process (`accepted: ...` or `refused: ...`) and, once the
//! new controller commands, logs a `Swap` event (see `cosim`).

use crate::roles::parse_law;
use anyhow::{Result, bail};
use bus::samples::{ControlKind, ControlRequest, Event, EventKind, Header};
use bus::{Bus, RunId, SUPERVISOR_ROLE, Wake, members, with_waiter};
use std::time::{Duration, Instant};

/// Arguments of `ballbot swap`.
#[derive(Debug, Clone, clap::Args)]
pub struct SwapArgs {
    /// The run's id (printed by `ballbot run` at start).
    pub run_id: String,
    /// The new controller law (hsmc-eso, pd-eso, lqr-3d).
    #[arg(long)]
    pub controller: String,
    /// How long to wait for the new controller to become active, in seconds.
    #[arg(long, default_value_t = 30.0)]
    pub timeout: f64,
}

/// Instance ids of `ballbot swap` processes start here (above any component's).
const CLIENT_BASE: u64 = 1 << 32;

/// Runs `ballbot swap`; returns the text of the supervisor's `Swap` event.
pub fn run(args: &SwapArgs) -> Result<String> {
    let run = RunId::new(&args.run_id)?;
    parse_law(&args.controller)?;
    if !members(&run)?.iter().any(|m| m.role == SUPERVISOR_ROLE && m.alive) {
        bail!("no live run `{run}` on this machine (`ballbot run` prints its run id at start)");
    }
    let id = CLIENT_BASE + u64::from(std::process::id());
    let bus = Bus::open(&run, "swap", id)?;
    let events = bus.subscriber::<Event>()?;
    let control = bus.publisher::<ControlRequest>()?;
    let header = Header { sender: id, ..Header::default() };
    control.publish(&ControlRequest::new(header, ControlKind::Swap, &args.controller))?;
    let deadline = Instant::now() + Duration::from_secs_f64(args.timeout.max(0.0));
    let answer = with_waiter(&[&events], |w| -> Result<String> {
        let mut accepted = false;
        loop {
            let mut received = Vec::new();
            events.drain(|e| received.push(e))?;
            for e in received {
                if e.kind == EventKind::Info as u64 && e.subject == id {
                    if !e.text().starts_with("accepted") {
                        bail!("the supervisor {}", e.text());
                    }
                    eprintln!("{}", e.text());
                    accepted = true;
                } else if accepted && e.kind == EventKind::Swap as u64 {
                    return Ok(e.text().to_owned());
                }
            }
            let now = Instant::now();
            if now >= deadline {
                bail!("no answer from run `{run}` within {:.0} s", args.timeout);
            }
            let nap = (deadline - now).min(Duration::from_millis(100));
            if w.wait(nap)? == Wake::Terminate {
                bail!("interrupted");
            }
            if !members(&run)?.iter().any(|m| m.role == SUPERVISOR_ROLE && m.alive) {
                bail!("run `{run}` ended before the swap");
            }
        }
    })??;
    println!("{answer}");
    Ok(answer)
}
