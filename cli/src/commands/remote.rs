//! A remote controller's proxy on the supervisor's host. `ballbot run --listen <locator>` keeps
//! one `ballbot remote-proxy --listen <locator> --run <run-id>` waiting ([`StandbyProxies`]):
//! it waits for a remote controller with the run key (crate `link`), then attaches to the run
//! as a standby (shown by `ballbot ps` as `remote: ... via <locator>`, made active with
//! `ballbot swap <run-id> --to <instance>`) and forwards each step's input to the remote and
//! its output back; when it ends (the link lost, the remote gone), the next one waits for the
//! remote to rejoin. With `[controller] remote = true` the run's first controller is instead a
//! proxy the supervisor starts (and restarts), without `--run`. Either way the remote is
//! admitted under the same trust rules as a local controller, and a remote that misses the step
//! deadline is the supervisor's business (fallback or hold). Every refused remote is reported
//! on stderr and as an `Info` event in the run's log.

use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use bus::samples::{Event, EventKind, Header, InstanceId};
use bus::{Bus, Publisher, RunId};
use link::{LinkError, Listener, Peer, Refusal, RunKey};
use protocol::{Controller, Input, Join, Output, PROTOCOL_VERSION, RUN_ENV, serve};

/// How often a proxy waiting for a remote looks whether the run is still live (it waits as
/// long as the run lasts; a first controller's wait is ended by the start-up deadline).
const LOOK_EVERY: Duration = Duration::from_millis(200);

/// How long the proxy waits for the remote's answer to a step before it gives the link up
/// (the supervisor's step deadline has long decided the step by then).
const PATIENCE: Duration = Duration::from_secs(1);

/// How long a standby proxy has to end by itself once the run is over (it says bye to its
/// remote), before it is killed.
const STOP_GRACE: Duration = Duration::from_secs(2);

/// Arguments of `ballbot remote-proxy`.
#[derive(Debug, clap::Args)]
pub struct RemoteProxyArgs {
    /// The locator to listen on for the remote controller (e.g. tcp/10.0.0.1:7447).
    #[arg(long, value_name = "LOCATOR")]
    pub listen: String,
    /// Attach the remote to this live run as a standby controller; without it, the proxy is the
    /// controller the supervisor started (`[controller] remote = true`).
    #[arg(long, value_name = "RUN-ID")]
    pub run: Option<String>,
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
    let run = match &args.run {
        Some(run) => run.clone(),
        None => std::env::var(RUN_ENV).with_context(|| {
            format!("remote-proxy is started by `ballbot run --listen` ({RUN_ENV} unset)")
        })?,
    };
    let log = RunLog::open(&run)?;
    let listener = Listener::open(&args.listen, key, &run, PROTOCOL_VERSION)?;
    eprintln!("ballbot: run {run} waits for a remote controller at {}", args.listen);
    let refused = |refusal: &Refusal| log.refused(&args.listen, refusal);
    let Some(peer) = accept(&listener, &RunId::new(&run)?, refused)? else {
        return Ok(());
    };
    eprintln!("ballbot: remote controller {:?} joined at {}", peer.describe, args.listen);
    let describe = format!("remote: {} via {}", peer.describe, args.listen);
    let join = match &args.run {
        Some(run) => Join::attach(run, &describe)?,
        None => Join::from_env(&describe)?,
    };
    let mut forward = Forward { peer };
    let served = serve(&mut forward, &join);
    forward.peer.bye()?;
    served?;
    Ok(())
}

/// The first remote that `listener` admits, while run `run` lives (`None` once it has ended).
fn accept(
    listener: &Listener,
    run: &RunId,
    mut refused: impl FnMut(&Refusal),
) -> Result<Option<Peer>> {
    loop {
        match listener.accept(LOOK_EVERY, &mut refused) {
            Ok(peer) => return Ok(Some(peer)),
            Err(LinkError::NoRemote { .. }) if bus::supervisor_of(run).is_ok() => {}
            Err(LinkError::NoRemote { .. }) => return Ok(None),
            Err(e) => return Err(e.into()),
        }
    }
}

/// The run's event log, as the proxy writes to it (a process the supervisor started may).
struct RunLog {
    events: Publisher<Event>,
    me: InstanceId,
    /// The node the publisher belongs to.
    _node: Bus,
}

impl RunLog {
    fn open(run: &str) -> Result<Self> {
        let me = InstanceId::client(std::process::id());
        let node = Bus::open(&RunId::new(run)?, "remote-proxy", me)?;
        Ok(Self { events: node.publisher::<Event>()?, me, _node: node })
    }

    /// Reports `refusal` of a remote at `locator` on stderr and as an `Info` event naming the
    /// remote's session (zenoh tells the receiver no sender address).
    fn refused(&self, locator: &str, refusal: &Refusal) {
        eprintln!(
            "ballbot: refused a remote controller at {locator} (session {}, says it is {:?}): {}",
            refusal.session, refusal.claimed, refusal.reason
        );
        let reason = refusal.reason.split(':').next().unwrap_or_default();
        let text = format!("refused remote session {}: {reason}", refusal.session);
        let event = Event::new(
            Header { sender: self.me, ..Header::default() },
            EventKind::Info,
            self.me,
            &text,
        );
        if let Err(e) = self.events.publish(&event) {
            eprintln!("ballbot: could not log the refusal in the run: {e}");
        }
    }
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

/// `ballbot run --listen` without `[controller] remote = true`: one standby proxy
/// (`ballbot remote-proxy --listen <locator> --run <run-id>`) at a time, started again each time
/// the last one ends, for as long as the run lasts.
pub struct StandbyProxies {
    stop: Arc<AtomicBool>,
    keeper: JoinHandle<()>,
}

impl StandbyProxies {
    /// Keeps a proxy listening at `locator` for run `run` once its supervisor is live.
    pub fn start(locator: &str, run: &RunId) -> Result<Self> {
        let me = std::env::current_exe().context("finding the ballbot executable")?;
        let mut proxy = Command::new(me);
        proxy.args(["remote-proxy", "--listen", locator, "--run", run.as_str()]);
        // In a process group of its own, as any attached controller: the supervisor may kill
        // it when it hangs (a cut link), which it does not do to a process of its own group.
        proxy.stdin(Stdio::null()).process_group(0);
        let stop = Arc::new(AtomicBool::new(false));
        let (flag, run) = (stop.clone(), run.clone());
        let keeper = std::thread::spawn(move || keep(&mut proxy, &run, &flag));
        Ok(Self { stop, keeper })
    }

    /// Ends the proxy of the moment (it has `STOP_GRACE` to say bye) once the run is over.
    pub fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.keeper.join();
    }
}

/// Starts `proxy` again each time it ends, until `stop`.
fn keep(proxy: &mut Command, run: &RunId, stop: &AtomicBool) {
    let nap = Duration::from_millis(50);
    while !stop.load(Ordering::Relaxed) && bus::supervisor_of(run).is_err() {
        std::thread::sleep(nap);
    }
    while !stop.load(Ordering::Relaxed) {
        let mut child = match proxy.spawn() {
            Ok(child) => child,
            Err(e) => {
                eprintln!("warning: cannot start the remote controller's proxy: {e}");
                return;
            }
        };
        while !stop.load(Ordering::Relaxed) && matches!(child.try_wait(), Ok(None)) {
            std::thread::sleep(nap);
        }
        if stop.load(Ordering::Relaxed) {
            end(child);
            return;
        }
        std::thread::sleep(2 * nap);
    }
}

/// Ends a proxy at the end of the run: it has [`STOP_GRACE`] to exit by itself, then SIGKILL.
fn end(mut child: Child) {
    let start = Instant::now();
    while start.elapsed() < STOP_GRACE && matches!(child.try_wait(), Ok(None)) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}
