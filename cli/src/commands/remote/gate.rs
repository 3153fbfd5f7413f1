//! [`Gate`]: the run's one door for remote controllers. A thread of `ballbot run` holds the
//! zenoh listener at `--listen`'s locator (one TCP port, one zenoh session: every remote's
//! messages are already keyed by its own random session id, `link::transport`), admits each
//! remote with the run key, and hands it to a proxy process of its own over a Unix socket
//! ([`relay`](super::relay)): the proxy joins the run as its own instance and sends each step's
//! input through the socket; the gate carries it to that remote ([`Peer::step`]) and the
//! output back.
//!
//! Why a socket to the gate rather than a zenoh session per proxy routed through the gate's:
//! the remote already talks to one session, which has to stay up for as long as the run
//! listens; routing would put that session in zenoh's router mode, start a zenoh runtime in
//! every proxy, and make each proxy wait until the remote's subscriptions have reached it
//! before its welcome could be heard. The socket is one local hop, keeps the network side
//! exactly as with one remote, and its close tells the gate that a proxy is gone (killed as
//! hung, or ended), which drops that remote's [`Peer`] and so its liveliness token: that remote
//! alone rejoins; the others do not notice.

use std::collections::VecDeque;
use std::fs::Permissions;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::{UnixListener, UnixStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use bus::samples::{Event, EventKind, Header, InstanceId};
use bus::{Bus, Publisher, RunId};
use link::{LinkError, Listener, Peer, Refusal, RunKey};
use protocol::PROTOCOL_VERSION;

use super::relay;

/// How often the gate's threads look whether the run is over.
const LOOK_EVERY: Duration = Duration::from_millis(50);

/// How long the gate waits for a remote's answer to a step before it gives the link up (the
/// supervisor's step deadline has long decided the step by then).
const PATIENCE: Duration = Duration::from_secs(1);

/// How long the standby proxies have to end by themselves once the run is over (each says bye
/// to its remote through the gate), before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(2);

/// The run's gate for remote controllers (see the module's doc); closed when dropped, after
/// the run: its standby proxies ended, every remote told the run is over.
pub struct Gate {
    shared: Arc<Shared>,
    keeper: Option<JoinHandle<()>>,
}

/// What the gate's threads share.
struct Shared {
    state: Mutex<State>,
    /// Signalled when a remote is admitted or the run ends.
    changed: Condvar,
    stop: AtomicBool,
    locator: String,
    run: RunId,
    /// `[controller] remote = true`: a remote goes to the run's first controller's proxy
    /// whenever that one holds none.
    first_is_remote: bool,
    socket: PathBuf,
}

/// The remotes and proxies of the moment.
#[derive(Default)]
struct State {
    /// Admitted remotes that no proxy holds yet, in the order they joined.
    admitted: VecDeque<Peer>,
    /// The proxy of the run's first controller holds a remote.
    first_holds: bool,
    /// Standby proxies started that hold no remote yet.
    standbys_waiting: usize,
    /// The standby proxies started (ended ones are reaped).
    children: Vec<Child>,
}

impl Gate {
    /// Opens the gate of run `run` at `locator` for remotes holding `key`; its socket is bound
    /// at once (the supervisor's proxy may connect before the gate listens), the locator once
    /// the run's supervisor is live.
    pub fn open(locator: &str, key: RunKey, run: &RunId, first_is_remote: bool) -> Result<Self> {
        let socket = std::env::temp_dir().join(format!("ballbot-{run}.gate"));
        let _ = std::fs::remove_file(&socket);
        let proxies = UnixListener::bind(&socket).with_context(|| {
            format!("opening the remote controllers' gate {}", socket.display())
        })?;
        // Only this user's processes may take a remote.
        std::fs::set_permissions(&socket, Permissions::from_mode(0o600))?;
        proxies.set_nonblocking(true)?;
        let shared = Arc::new(Shared {
            state: Mutex::default(),
            changed: Condvar::new(),
            stop: AtomicBool::new(false),
            locator: locator.to_owned(),
            run: run.clone(),
            first_is_remote,
            socket,
        });
        let keeper = {
            let shared = shared.clone();
            std::thread::spawn(move || keep(&shared, key, proxies))
        };
        Ok(Self { shared, keeper: Some(keeper) })
    }

    /// The gate's socket, for `ballbot remote-proxy --gate`.
    pub fn socket(&self) -> &Path {
        &self.shared.socket
    }
}

impl Drop for Gate {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.shared.changed.notify_all();
        if let Some(keeper) = self.keeper.take() {
            let _ = keeper.join();
        }
        let _ = std::fs::remove_file(&self.shared.socket);
    }
}

/// The gate's life: proxies served as they connect, remotes admitted until the run is over,
/// then everything ended in order (the listener last: the remotes' byes go through it).
fn keep(shared: &Arc<Shared>, key: RunKey, proxies: UnixListener) {
    let connections = {
        let shared = shared.clone();
        std::thread::spawn(move || serve_proxies(&shared, &proxies))
    };
    let listener = match listen(shared, key) {
        Ok(listener) => listener,
        Err(e) => {
            eprintln!("error: no remote controller can join at {}: {e:#}", shared.locator);
            None
        }
    };
    while !shared.stopped() {
        std::thread::sleep(LOOK_EVERY);
    }
    shared.end_standbys();
    for (stream, thread) in connections.join().unwrap_or_default() {
        let _ = stream.shutdown(std::net::Shutdown::Both);
        let _ = thread.join();
    }
    for peer in shared.lock().admitted.drain(..) {
        let _ = peer.bye();
    }
    drop(listener);
}

/// Once the run's supervisor is live: listens at the locator and admits remotes until the run
/// is over; the listener, kept open until every remote has been told.
fn listen(shared: &Shared, key: RunKey) -> Result<Option<Listener>> {
    let Some(log) = run_log(shared)? else { return Ok(None) };
    let listener = Listener::open(&shared.locator, key, shared.run.as_str(), PROTOCOL_VERSION)?;
    eprintln!("ballbot: run {} waits for a remote controller at {}", shared.run, shared.locator);
    while !shared.stopped() {
        match listener.accept(LOOK_EVERY, |refusal| log.refused(&shared.locator, refusal)) {
            Ok(peer) => shared.admitted(peer),
            Err(LinkError::NoRemote { .. }) => {}
            Err(e) => return Err(e.into()),
        }
        shared.lock().children.retain_mut(|child| matches!(child.try_wait(), Ok(None)));
    }
    Ok(Some(listener))
}

/// The run's log, as soon as its supervisor has set the run up (its node is listed a little
/// before its doorbell page exists); `None` if the run is over first.
fn run_log(shared: &Shared) -> Result<Option<RunLog>> {
    loop {
        let opened = bus::supervisor_of(&shared.run)
            .map_err(anyhow::Error::from)
            .and_then(|_| RunLog::open(&shared.run));
        match opened {
            Ok(log) => return Ok(Some(log)),
            Err(e) if shared.stopped() => return Err(e),
            Err(_) => std::thread::sleep(LOOK_EVERY),
        }
    }
}

/// Serves each proxy that connects, on a thread of its own, until the run is over; each
/// connection (to shut down at the end) and its thread.
fn serve_proxies(
    shared: &Arc<Shared>,
    proxies: &UnixListener,
) -> Vec<(UnixStream, JoinHandle<()>)> {
    let mut served = Vec::new();
    while !shared.stopped() {
        let Ok((stream, _)) = proxies.accept() else {
            std::thread::sleep(LOOK_EVERY / 5);
            continue;
        };
        let (Ok(()), Ok(kept)) = (stream.set_nonblocking(false), stream.try_clone()) else {
            continue;
        };
        let shared = shared.clone();
        served.push((kept, std::thread::spawn(move || hand_to_proxy(&shared, stream))));
    }
    served
}

/// Hands the proxy at `stream` the next admitted remote and carries its steps.
fn hand_to_proxy(shared: &Shared, mut stream: UnixStream) {
    let Ok((role, _)) = relay::receive(&mut stream) else { return };
    let first = role == relay::FIRST;
    let Some(mut peer) = shared.take(first) else { return };
    let describe = format!("remote: {} via {}", peer.describe, shared.locator);
    if relay::send(&mut stream, relay::DESCRIBE, describe.as_bytes()).is_ok() {
        carry(&mut stream, &mut peer);
    }
    if first {
        shared.lock().first_holds = false;
    }
}

/// Carries each input of the proxy at `stream` to `peer` and its output back, until the proxy
/// says bye (passed on to the remote) or is gone (then `peer` is dropped with its liveliness
/// token, and the remote rejoins).
fn carry(stream: &mut UnixStream, peer: &mut Peer) {
    while let Ok((kind, bytes)) = relay::receive(stream) {
        let reply = match kind {
            relay::INPUT => link::wire::decode_input(&bytes)
                .map_err(|e| format!("the proxy's input: {e}"))
                .and_then(|input| peer.step(&input, PATIENCE).map_err(|e| e.to_string())),
            relay::BYE => {
                let _ = peer.bye();
                return;
            }
            _ => return,
        };
        let sent = match reply {
            Ok(output) => relay::send(stream, relay::OUTPUT, &link::wire::encode_output(&output)),
            Err(reason) => relay::send(stream, relay::FAILED, reason.as_bytes()),
        };
        if sent.is_err() {
            return;
        }
    }
}

impl Shared {
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Queues `peer` for a proxy: the first controller's when `remote = true` and it holds
    /// none, else a standby's, started for it.
    fn admitted(&self, peer: Peer) {
        eprintln!("ballbot: remote controller {:?} joined at {}", peer.describe, self.locator);
        let mut state = self.lock();
        state.admitted.push_back(peer);
        let to_standby = !self.first_is_remote || state.first_holds;
        if to_standby && state.admitted.len() > state.standbys_waiting {
            match self.start_standby() {
                Ok(child) => {
                    state.children.push(child);
                    state.standbys_waiting += 1;
                }
                Err(e) => eprintln!("warning: cannot start a remote controller's proxy: {e:#}"),
            }
        }
        self.changed.notify_all();
    }

    /// `ballbot remote-proxy --gate <socket> --run <run-id>`, in a process group of its own
    /// as any attached controller: the supervisor may kill it when it hangs (a cut link),
    /// which it does not do to a process of its own group.
    fn start_standby(&self) -> Result<Child> {
        let me = std::env::current_exe().context("finding the ballbot executable")?;
        let mut proxy = Command::new(me);
        proxy.arg("remote-proxy").arg("--gate").arg(&self.socket);
        proxy.args(["--run", self.run.as_str()]).stdin(Stdio::null()).process_group(0);
        Ok(proxy.spawn()?)
    }

    /// The next admitted remote for a proxy (`first`: the run's first controller's), waiting
    /// for one; `None` once the run is over.
    fn take(&self, first: bool) -> Option<Peer> {
        let mut state = self.lock();
        while !self.stopped() {
            if let Some(peer) = state.admitted.pop_front() {
                if first {
                    state.first_holds = true;
                } else {
                    state.standbys_waiting = state.standbys_waiting.saturating_sub(1);
                }
                return Some(peer);
            }
            state = match self.changed.wait_timeout(state, LOOK_EVERY) {
                Ok((state, _)) => state,
                Err(poisoned) => poisoned.into_inner().0,
            };
        }
        None
    }

    /// Ends the standby proxies once the run is over: [`STOP_GRACE`] to exit by themselves,
    /// then SIGKILL.
    fn end_standbys(&self) {
        let mut children = std::mem::take(&mut self.lock().children);
        let start = Instant::now();
        while start.elapsed() < STOP_GRACE
            && children.iter_mut().any(|c| matches!(c.try_wait(), Ok(None)))
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        for mut child in children {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The run's event log, as the gate writes to it (from the supervisor's process).
struct RunLog {
    events: Publisher<Event>,
    me: InstanceId,
    /// The node the publisher belongs to.
    _node: Bus,
}

impl RunLog {
    fn open(run: &RunId) -> Result<Self> {
        let me = InstanceId::client(std::process::id());
        let node = Bus::open(run, "remote-gate", me)?;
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
