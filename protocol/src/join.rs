//! Which run a controller process joins, as whom, and the handshake that admits it.
//!
//! A controller the supervisor starts (the scenario's `[controller] exec`, an `[[events]]`
//! swap, `ballbot swap --exec`) finds its run and instance id in the environment
//! ([`RUN_ENV`], [`INSTANCE_ENV`], [`CPU_ENV`]; `Bus::open` reads the run's doorbell page from
//! [`bus::bells::PAGE_ENV`]). One the user starts by hand attaches with `--run <run-id>` and
//! takes the instance id [`InstanceId::attached`]`(pid)`; it waits as a standby until
//! `ballbot swap <run-id> --to <instance>` makes it active. One on another host joins with
//! `--connect <locator>` (and `--key <hex>` or `BALLBOT_RUN_KEY`) the run that
//! `ballbot run --listen <locator>` started ([`Join::connect`], crate `link`).

use std::time::{Duration, Instant};

use bus::samples::{Admission, Header, InstanceId, JoinRequest, PROTOCOL_VERSION};
use bus::{Bus, BusError, RunId, Wake, with_waiter};

/// Environment variable with the run id, set by the supervisor for the processes it starts.
pub const RUN_ENV: &str = "BALLBOT_RUN_ID";
/// Environment variable with the instance id, likewise.
pub const INSTANCE_ENV: &str = "BALLBOT_INSTANCE";
/// Environment variable with the lockstep's CPU, likewise (absent: do not pin).
pub const CPU_ENV: &str = "BALLBOT_CPU";
/// Environment variable with the supervisor's process id, likewise (a controller started
/// through a wrapper, `sh -c` or `strace`, is not the supervisor's child).
pub const SUPERVISOR_ENV: &str = bus::SUPERVISOR_PID_ENV;

/// How long a joining controller waits for the supervisor's admission.
pub const ADMISSION_TIMEOUT: Duration = Duration::from_secs(10);

/// The bus role of every controller process.
pub const CONTROLLER_ROLE: &str = "controller";

/// Where and as whom a controller joins.
#[derive(Clone, Debug, PartialEq)]
pub struct Join {
    /// The run.
    pub run: RunId,
    /// This process's instance id (stamped into every command).
    pub instance: InstanceId,
    /// The CPU to pin the process to once it has joined (the lockstep's).
    pub cpu: Option<usize>,
    /// What the controller is, for `ballbot ps` (a law name, a command line).
    pub describe: String,
    /// The protocol version the controller was written for.
    pub protocol_version: u64,
    /// Whether the supervisor started this process (then it is the process's parent); an
    /// attached one finds the supervisor in the run's node list.
    pub spawned: bool,
    /// A run on another host, joined over the network (`--connect`): then `run` and
    /// `instance` are this host's placeholders, the run's end names the controller.
    pub remote: Option<link::Remote>,
}

/// Why a controller could not join.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// Neither `--run` nor the supervisor's environment says which run to join.
    #[error(
        "no run to join: pass --run <run-id> (printed by `ballbot run`) to attach to a live \
         run, or let the supervisor start this controller (scenario `exec`, `ballbot swap --exec`)"
    )]
    NoRun,
    /// A value of the environment or the arguments is malformed.
    #[error("{name} = {value:?}: {reason}")]
    Malformed {
        /// The variable or argument.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// The run has no live supervisor.
    #[error("run `{0}` has no live supervisor (it ended, or the run id is wrong)")]
    NoSupervisor(RunId),
    /// The supervisor did not answer.
    #[error("run `{run}` did not answer the join request within {timeout:?}")]
    NoAnswer {
        /// The run.
        run: RunId,
        /// How long it waited.
        timeout: Duration,
    },
    /// The supervisor refused this controller.
    #[error("run `{run}` refused controller {instance}: {reason}")]
    Refused {
        /// The run.
        run: RunId,
        /// This instance.
        instance: InstanceId,
        /// The supervisor's reason (e.g. both protocol versions).
        reason: String,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// `--connect` without a usable run key.
    #[error("--connect: {0}")]
    Key(#[from] link::KeyError),
}

/// The placeholder run id of a controller joined over the network (the run's own id is the
/// supervisor host's).
const REMOTE_RUN: &str = "remote";

impl Join {
    /// From the command line (`--run <run-id>` attaches, `--connect <locator>` with
    /// `--key <hex>` joins a run on another host) or else the supervisor's environment.
    /// `args` are the process's arguments after the program name; others are left alone.
    pub fn from_args_or_env(
        args: impl IntoIterator<Item = String>,
        describe: &str,
    ) -> Result<Self, JoinError> {
        let mut args = args.into_iter();
        let (mut run, mut connect, mut key) = (None, None, None);
        while let Some(arg) = args.next() {
            for (name, value) in
                [("--run", &mut run), ("--connect", &mut connect), ("--key", &mut key)]
            {
                if let Some(given) = arg.strip_prefix(name).and_then(|a| a.strip_prefix('=')) {
                    *value = Some(given.to_owned());
                } else if arg == name {
                    *value = args.next();
                }
            }
        }
        match (run, connect) {
            (_, Some(locator)) => Self::connect(&locator, key.as_deref(), describe),
            (Some(run), None) => Self::attach(&run, describe),
            (None, None) => Self::from_env(describe),
        }
    }

    /// Joins the run listening at `locator` on another host, with run key `key` (hex; else
    /// `BALLBOT_RUN_KEY`).
    pub fn connect(locator: &str, key: Option<&str>, describe: &str) -> Result<Self, JoinError> {
        Ok(Self {
            remote: Some(link::Remote::new(locator, key)?),
            ..Self::attach(REMOTE_RUN, describe)?
        })
    }

    /// Attaches to run `run` as standby instance [`InstanceId::attached`]`(pid)`.
    pub fn attach(run: &str, describe: &str) -> Result<Self, JoinError> {
        Ok(Self {
            run: parse_run("--run", run)?,
            instance: InstanceId::attached(std::process::id()),
            cpu: None,
            describe: describe.to_owned(),
            protocol_version: PROTOCOL_VERSION,
            spawned: false,
            remote: None,
        })
    }

    /// From [`RUN_ENV`], [`INSTANCE_ENV`] and [`CPU_ENV`].
    pub fn from_env(describe: &str) -> Result<Self, JoinError> {
        let run = std::env::var(RUN_ENV).map_err(|_| JoinError::NoRun)?;
        let instance = std::env::var(INSTANCE_ENV).map_err(|_| JoinError::NoRun)?;
        let number = |name, value: String| {
            value.parse().map_err(|e: std::num::ParseIntError| JoinError::Malformed {
                name,
                value,
                reason: e.to_string(),
            })
        };
        let cpu = match std::env::var(CPU_ENV) {
            Ok(cpu) => Some(number(CPU_ENV, cpu)? as usize),
            Err(_) => None,
        };
        Ok(Self {
            run: parse_run(RUN_ENV, &run)?,
            instance: InstanceId(number(INSTANCE_ENV, instance)?),
            cpu,
            describe: describe.to_owned(),
            protocol_version: PROTOCOL_VERSION,
            spawned: true,
            remote: None,
        })
    }

    /// The run's supervisor process: as [`SUPERVISOR_ENV`] says (or this process's parent) if
    /// the supervisor started it, else as [`bus::supervisor_of`] finds it (the pid of a
    /// generated run id, or the oldest live supervisor node of the run).
    pub fn supervisor_pid(&self) -> Result<u32, JoinError> {
        if self.spawned {
            return match std::env::var(SUPERVISOR_ENV) {
                Ok(pid) => pid.parse().map_err(|e: std::num::ParseIntError| JoinError::Malformed {
                    name: SUPERVISOR_ENV,
                    value: pid,
                    reason: e.to_string(),
                }),
                // SAFETY: getppid has no preconditions.
                Err(_) => Ok(unsafe { libc::getppid() } as u32),
            };
        }
        match bus::supervisor_of(&self.run) {
            Err(BusError::NoSupervisor { run }) => Err(JoinError::NoSupervisor(run)),
            found => Ok(found?),
        }
    }

    /// Asks the run's supervisor to admit this controller; returns its admission.
    pub fn handshake(&self, bus: &Bus) -> Result<Admission, JoinError> {
        let answers = bus.subscriber::<Admission>()?;
        let requests = bus.publisher::<JoinRequest>()?;
        let header = Header { sender: self.instance, ..Header::default() };
        let pid = u64::from(std::process::id());
        requests.publish(&JoinRequest::new(header, self.protocol_version, pid, &self.describe))?;
        let end = Instant::now() + ADMISSION_TIMEOUT;
        let admission = with_waiter(&[&answers], |w| -> Result<Option<Admission>, JoinError> {
            loop {
                let mut mine = None;
                answers.drain(|a| {
                    if a.instance == self.instance {
                        mine = Some(a);
                    }
                })?;
                if mine.is_some() {
                    return Ok(mine);
                }
                if !bus.supervisor_alive()? {
                    return Err(JoinError::NoSupervisor(self.run.clone()));
                }
                let left = end.saturating_duration_since(Instant::now());
                if left.is_zero()
                    || w.wait(left.min(Duration::from_millis(100)))? == Wake::Terminate
                {
                    return Ok(None);
                }
            }
        })??;
        let admission = admission.ok_or_else(|| JoinError::NoAnswer {
            run: self.run.clone(),
            timeout: ADMISSION_TIMEOUT,
        })?;
        if admission.admitted == 0 {
            return Err(JoinError::Refused {
                run: self.run.clone(),
                instance: self.instance,
                reason: admission.text().to_owned(),
            });
        }
        Ok(admission)
    }
}

fn parse_run(name: &'static str, value: &str) -> Result<RunId, JoinError> {
    RunId::new(value).map_err(|e| JoinError::Malformed {
        name,
        value: value.to_owned(),
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_argument_attaches_with_the_pid_instance() {
        let args = ["--gain", "3", "--run", "demo-1"].map(String::from);
        let join = Join::from_args_or_env(args, "mine").unwrap();
        assert_eq!(join.run.as_str(), "demo-1");
        assert_eq!(join.instance, InstanceId::attached(std::process::id()));
        assert_eq!(join.protocol_version, PROTOCOL_VERSION);
        let joined = Join::from_args_or_env(["--run=demo-2".to_owned()], "mine").unwrap();
        assert_eq!(joined.run.as_str(), "demo-2");
        assert!(matches!(
            Join::from_args_or_env(["--run".to_owned(), "no/slash".to_owned()], "x"),
            Err(JoinError::Malformed { name: "--run", .. })
        ));
    }

    #[test]
    fn connect_argument_joins_over_the_network_with_the_key() {
        let key = link::RunKey::generate().unwrap().hex();
        let args = ["--connect", "tcp/10.0.0.1:7447", "--gain", "3", "--key"].map(String::from);
        let join = Join::from_args_or_env(args.into_iter().chain([key.clone()]), "mine").unwrap();
        let remote = join.remote.expect("a remote join");
        assert_eq!(remote.locator, "tcp/10.0.0.1:7447");
        assert_eq!(remote.key.hex(), key);
        let bad = ["--connect=tcp/10.0.0.1:7447".to_owned(), "--key=12".to_owned()];
        assert!(matches!(Join::from_args_or_env(bad, "x"), Err(JoinError::Key(_))));
    }
}
