//! Remote controllers on the supervisor's host. `ballbot run --listen <locator>` opens the
//! run's [`Gate`]: it holds the one zenoh listener at the locator, admits every remote with the
//! run key (crate `link`) and hands each to a proxy process of its own
//! (`ballbot remote-proxy`, [`proxy`]): a standby it starts (`--run <run-id>`, listed by
//! `ballbot ps` as `attached: remote: ... via <locator>`, made active with
//! `ballbot swap <run-id> --to <instance>`), or, with `[controller] remote = true`, the run's
//! first controller, which the supervisor starts (and restarts). So several remotes join one
//! run, each as its own instance, and one's link cut or exit ends only its own proxy. Every
//! remote is admitted under the same trust rules as a local controller, a remote that misses
//! the step deadline is the supervisor's business (fallback or hold), and every refused
//! remote is reported on stderr and as an `Info` event in the run's log.

mod gate;
mod proxy;
mod relay;

use anyhow::Result;
use link::RunKey;

pub use gate::Gate;
pub use proxy::{RemoteProxyArgs, run};

/// The run key of `ballbot run --listen`: [`link::KEY_ENV`] if set, else a fresh one.
pub fn run_key() -> Result<RunKey> {
    Ok(match RunKey::from_env()? {
        Some(key) => key,
        None => RunKey::generate()?,
    })
}
