//! `ballbot swap <run-id> --controller <law> | --exec <command> | --fmu <file> | --to <instance>`:
//! asks a live run's supervisor, from another terminal, to hot-swap its controller, and waits until
//! the new one is active. `ballbot ps <run-id>` lists the run's processes.
//!
//! A request is a [`ControlRequest`] on the run's `control` topic; the supervisor answers with
//! `Info` events addressed to this process (`accepted: ...` or `refused: ...`, or one line per
//! process for `ps`) and, once the new controller commands, logs a `Swap` event (see `cosim`).

use anyhow::{Context, Result, bail};
use bus::samples::{ControlKind, ControlRequest, Event, EventKind, Header, InstanceId};
use bus::{Bus, Publisher, RunId, Subscriber, Wake, with_waiter};
use sim::scenario::{ExecSpec, FmuConfig};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use supervisor::role::parse_law;

/// Arguments of `ballbot swap`.
#[derive(Debug, Clone, clap::Args)]
#[command(group(clap::ArgGroup::new("to_what").required(true).args(["controller", "exec", "fmu", "to"])))]
pub struct SwapArgs {
    /// The run's id (printed by `ballbot run` at start).
    pub run_id: String,
    /// A built-in law (hsmc-eso, pd-eso, lqr-3d), started as a new process.
    #[arg(long)]
    pub controller: Option<String>,
    /// An external controller's command line (e.g. "python3 my_controller.py"), started by the
    /// supervisor in this directory.
    #[arg(long)]
    pub exec: Option<String>,
    /// A controller FMU (FMI 3.0 Co-Simulation, see the README), stepped by a new controller
    /// process; checked here before the request goes out.
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// The instance id of an attached standby controller (see `ballbot ps`).
    #[arg(long)]
    pub to: Option<u64>,
    /// How long to wait for the new controller to become active, in seconds.
    #[arg(long, default_value_t = 30.0, value_parser = super::flags::positive)]
    pub timeout: f64,
}

/// Arguments of `ballbot ps`.
#[derive(Debug, Clone, clap::Args)]
pub struct PsArgs {
    /// The run's id (printed by `ballbot run` at start).
    pub run_id: String,
}

/// How long `ps` waits for the list.
const PS_TIMEOUT: Duration = Duration::from_secs(5);

/// A connection to a live run's supervisor. Its request publisher lives as long as the
/// client: a sample whose publisher is gone may be discarded before the supervisor reads it.
struct Client {
    run: RunId,
    id: InstanceId,
    requests: Publisher<ControlRequest>,
    events: Subscriber<Event>,
    /// The node the ports belong to.
    node: Bus,
}

impl Client {
    /// Joins run `run_id` as a client `role`; fails if it has no live supervisor.
    fn open(run_id: &str, role: &str) -> Result<Self> {
        let run = RunId::new(run_id)?;
        if bus::supervisor_of(&run).is_err() {
            bail!("no live run `{run}` on this machine (`ballbot run` prints its run id at start)");
        }
        let id = InstanceId::client(std::process::id());
        let bus = Bus::open(&run, role, id)?;
        let events = bus.subscriber::<Event>()?;
        let requests = bus.publisher::<ControlRequest>()?;
        Ok(Self { run, id, requests, events, node: bus })
    }

    /// Sends a request of `kind` with `text`.
    fn request(&self, kind: ControlKind, text: &str) -> Result<()> {
        let header = Header { sender: self.id, ..Header::default() };
        let Some(request) = ControlRequest::new(header, kind, text) else {
            bail!("the request is longer than {} bytes", bus::samples::REQUEST_TEXT_LEN);
        };
        self.requests.publish(&request)?;
        Ok(())
    }

    /// Calls `on_event` with every event until it returns a value or `timeout` passes.
    fn until<T>(
        &self,
        timeout: Duration,
        mut on_event: impl FnMut(&Event) -> Result<Option<T>>,
    ) -> Result<T> {
        let start = Instant::now();
        with_waiter(&[&self.events], |w| -> Result<T> {
            loop {
                let mut received = Vec::new();
                self.events.drain(|e| received.push(e))?;
                for e in &received {
                    if let Some(answer) = on_event(e)? {
                        return Ok(answer);
                    }
                }
                let waited = start.elapsed();
                if waited >= timeout {
                    bail!(
                        "no answer from run `{}` within {:.1} s",
                        self.run,
                        timeout.as_secs_f64()
                    );
                }
                let nap = (timeout - waited).min(Duration::from_millis(100));
                if w.wait(nap)? == Wake::Terminate {
                    bail!("interrupted");
                }
                if !self.node.supervisor_alive()? {
                    bail!("run `{}` ended", self.run);
                }
            }
        })?
    }

    /// Whether `e` is an answer addressed to this client.
    fn is_answer(&self, e: &Event) -> bool {
        e.kind == EventKind::Info as u64 && e.subject == self.id
    }
}

/// Runs `ballbot swap`; returns the text of the supervisor's `Swap` event.
pub fn run(args: &SwapArgs) -> Result<String> {
    let (kind, text) = match (&args.controller, &args.exec, &args.fmu, args.to) {
        (Some(law), ..) => {
            parse_law(law)?;
            (ControlKind::Swap, law.clone())
        }
        (_, Some(command), ..) => (ControlKind::SwapExec, exec_request(command)?),
        (_, _, Some(fmu), _) => (ControlKind::SwapFmu, fmu_request(fmu)?),
        (.., Some(instance)) => (ControlKind::SwapTo, instance.to_string()),
        (None, None, None, None) => {
            bail!("say what to swap to: --controller, --exec, --fmu or --to")
        }
    };
    let client = Client::open(&args.run_id, "swap")?;
    client.request(kind, &text)?;
    let (mut accepted, mut switched) = (false, None);
    let timeout = Duration::try_from_secs_f64(args.timeout).context("--timeout")?;
    // Accepted, then switched (a Swap event), then the new controller's first command taken.
    let answer = client.until(timeout, |e| {
        if client.is_answer(e) {
            if e.text().starts_with("took over") {
                return Ok(switched.take());
            }
            if !e.text().starts_with("accepted") {
                bail!("the supervisor {}", e.text());
            }
            eprintln!("{}", e.text());
            accepted = true;
        } else if accepted && switched.is_none() && e.kind == EventKind::Swap as u64 {
            switched = Some(e.text().to_owned());
        }
        Ok(None)
    })?;
    println!("{answer}");
    Ok(answer)
}

/// The JSON of an exec swap: the command line split as a shell would, and this directory.
fn exec_request(command: &str) -> Result<String> {
    let argv = shell_words::split(command)
        .with_context(|| format!("--exec {command:?} is not a command line"))?;
    if argv.is_empty() {
        bail!("--exec needs a program");
    }
    let cwd = std::env::current_dir().context("reading the current directory")?;
    Ok(serde_json::to_string(&ExecSpec { argv, cwd: Some(cwd) })?)
}

/// The JSON of an FMU swap: the FMU's absolute path, once it has passed the checks a run's
/// controller FMU passes.
fn fmu_request(fmu: &Path) -> Result<String> {
    let path = std::path::absolute(fmu).with_context(|| format!("--fmu {}", fmu.display()))?;
    let config = FmuConfig { path, ..FmuConfig::default() };
    crate::fmi_import::controller::check_one(&config)?;
    Ok(serde_json::to_string(&config)?)
}

/// Runs `ballbot ps`: prints the run's processes as a table; returns its lines.
pub fn ps(args: &PsArgs) -> Result<Vec<String>> {
    let client = Client::open(&args.run_id, "ps")?;
    client.request(ControlKind::List, "")?;
    let mut lines = Vec::new();
    client.until(PS_TIMEOUT, |e| {
        if !client.is_answer(e) {
            return Ok(None);
        }
        if e.text() == "end" {
            return Ok(Some(()));
        }
        lines.push(e.text().to_owned());
        Ok(None)
    })?;
    println!("ROLE\tINSTANCE\tPID\tSTATE\tCONTROLLER");
    for line in &lines {
        println!("{line}");
    }
    Ok(lines)
}
