//! The processes of a run: starting them (with a catch-up history on stdin), admitting
//! controllers the user attached, noticing when any of them exits, killing them, and the
//! restart budget.

use crate::affinity::CpuMask;
use crate::catch_up::History;
use crate::role::Role;
use anyhow::{Context, Result, bail};
use bus::RunId;
use sim::InstanceId;
use sim::scenario::ExecSpec;
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Environment variables that size the thread pools of numerical libraries; an external
/// controller gets 1 for each that its environment does not set.
const BLAS_THREAD_POOLS: [&str; 3] = ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"];

/// How the supervisor holds a process.
enum Handle {
    /// One it started: its child.
    Child(Child),
    /// One the user started and attached: its pid (not the supervisor's to reap).
    Attached(u32),
}

/// One process of the run.
struct Proc {
    role: Role,
    instance: InstanceId,
    handle: Handle,
    ready: bool,
    started: Instant,
    /// Descendants of a child found to be its (see [`Procs::owns`]), so that `/proc` is read
    /// once per process, not once per sample.
    descendants: RefCell<Vec<u32>>,
}

/// A process that has exited.
#[derive(Clone, Debug)]
pub struct Exit {
    /// Its role.
    pub role: Role,
    /// Its instance id.
    pub instance: InstanceId,
    /// How it ended (`None`: an attached process, whose status only its parent sees).
    pub status: Option<ExitStatus>,
}

impl Exit {
    /// `exited with code 2`, `killed by signal 9`.
    pub fn describe(&self) -> String {
        use std::os::unix::process::ExitStatusExt;
        let Some(status) = self.status else { return "ended (attached process)".to_owned() };
        match (status.code(), status.signal()) {
            (Some(code), _) => format!("exited with code {code}"),
            (None, Some(signal)) => format!("killed by signal {signal}"),
            (None, None) => "ended".to_owned(),
        }
    }

    /// Whether it ended on its own with exit code 0.
    pub fn success(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }
}

/// How processes are started.
#[derive(Clone, Debug)]
pub struct Launcher {
    /// The `ballbot` executable.
    pub exe: PathBuf,
    /// The scenario file every node loads.
    pub scenario: PathBuf,
    /// The run.
    pub run: RunId,
    /// The CPU of the lockstep's chain, which every component process pins itself to once it
    /// has joined (see [`crate::affinity`]; not the supervisor's), and the mask it starts with
    /// (the supervisor's before pinning).
    pub chain_cpu: Option<(usize, CpuMask)>,
    /// The supervisor's planned reference, handed to every planner process it starts on its
    /// stdin (`sim::plan_handover`), so that none plans it again; `None`: nothing to plan.
    pub plan: Option<Vec<u8>>,
}

/// Every process of a run that has not been seen to exit; killed when dropped.
pub struct Procs {
    launcher: Launcher,
    procs: Vec<Proc>,
    restarts: Vec<(Role, u32)>,
    max_restarts: u32,
}

impl Procs {
    /// No processes yet; each role may be restarted `max_restarts` times.
    pub fn new(launcher: Launcher, max_restarts: u32) -> Self {
        Self { launcher, procs: Vec::new(), restarts: Vec::new(), max_restarts }
    }

    /// Starts `ballbot node <role>` as `instance`, with the `controller` arguments (`--law ...`,
    /// `--fmu ...`) and `catch_up` written to its stdin (see `catch_up`); a planner gets the
    /// launcher's plan there.
    pub fn spawn(
        &mut self,
        role: Role,
        instance: InstanceId,
        controller: &[&str],
        catch_up: Option<History>,
    ) -> Result<()> {
        let l = &self.launcher;
        let mut command = std::process::Command::new(&l.exe);
        command
            .args(["node", role.name(), "--run-id", l.run.as_str()])
            .args(["--instance", &instance.to_string()])
            .arg("--scenario")
            .arg(&l.scenario);
        command.env(bus::SUPERVISOR_PID_ENV, std::process::id().to_string());
        if let Some(page) = bus::bells::created_page(&l.run) {
            command.env(bus::bells::PAGE_ENV, page);
        }
        command.args(controller);
        let stdin = match (catch_up, &l.plan) {
            (Some(history), _) => {
                command.arg("--catch-up");
                if history.last_is_live {
                    command.arg("--last-is-live");
                }
                Some(history.bytes)
            }
            (None, Some(plan)) if role == Role::Planner => {
                command.arg("--plan-on-stdin");
                Some(plan.clone())
            }
            (None, _) => None,
        };
        if let Some((cpu, mask)) = &l.chain_cpu {
            command.args(["--cpu", &cpu.to_string()]);
            mask.apply_to_child(&mut command);
        }
        command.stdin(if stdin.is_some() { Stdio::piped() } else { Stdio::null() });
        let what = format!("the {} process ({})", role.name(), l.exe.display());
        self.start(role, instance, command, &what, stdin)
    }

    /// Starts an external controller as `instance`; it finds its run, instance id, CPU and
    /// doorbell page in the environment (`protocol::RUN_ENV`, ..., `bus::bells::PAGE_ENV`).
    pub fn spawn_exec(&mut self, instance: InstanceId, exec: &ExecSpec) -> Result<()> {
        let l = &self.launcher;
        let Some((program, args)) = exec.argv.split_first() else {
            bail!("an exec controller needs a program");
        };
        let mut command = std::process::Command::new(program);
        command.args(args).env(protocol::RUN_ENV, l.run.as_str());
        command.env(protocol::INSTANCE_ENV, instance.to_string());
        command.env(protocol::SUPERVISOR_ENV, std::process::id().to_string());
        if let Some(page) = bus::bells::created_page(&l.run) {
            command.env(bus::bells::PAGE_ENV, page);
        }
        if let Some(cwd) = &exec.cwd {
            command.current_dir(cwd);
        }
        if let Some((cpu, mask)) = &l.chain_cpu {
            command.env(protocol::CPU_ENV, cpu.to_string());
            mask.apply_to_child(&mut command);
        }
        // It runs on the lockstep's one core, where a numerical library's thread pool (NumPy's
        // OpenBLAS starts a thread per CPU) can only compete with the controller itself.
        for pool in BLAS_THREAD_POOLS {
            if std::env::var_os(pool).is_none() {
                command.env(pool, "1");
            }
        }
        command.stdin(Stdio::null());
        let what = format!("the controller `{}`", exec.argv.join(" "));
        self.start(Role::Controller, instance, command, &what, None)
    }

    /// Holds an attached controller process (pid `pid`) as `instance`; it is ready once its
    /// node announces itself (after its admission it still has to create its ports).
    pub fn attach(&mut self, instance: InstanceId, pid: u32) {
        let handle = Handle::Attached(pid);
        let started = Instant::now();
        let descendants = RefCell::default();
        let role = Role::Controller;
        self.procs.push(Proc { role, instance, handle, ready: false, started, descendants });
    }

    /// Starts `command` and writes `stdin` to its stdin.
    fn start(
        &mut self,
        role: Role,
        instance: InstanceId,
        mut command: std::process::Command,
        what: &str,
        stdin: Option<Vec<u8>>,
    ) -> Result<()> {
        let mut child = command.spawn().with_context(|| format!("starting {what}"))?;
        if let (Some(bytes), Some(mut stdin)) = (stdin, child.stdin.take()) {
            // A thread, so that a large input never blocks the supervisor; a child that dies
            // before reading it is noticed as an exit.
            std::thread::spawn(move || {
                let _ = stdin.write_all(&bytes);
            });
        }
        let handle = Handle::Child(child);
        let (started, descendants) = (Instant::now(), RefCell::default());
        self.procs.push(Proc { role, instance, handle, ready: false, started, descendants });
        Ok(())
    }

    /// Marks `instance` as ready (its ComponentStart event arrived); false if it is unknown.
    pub fn mark_ready(&mut self, instance: InstanceId) -> bool {
        self.procs.iter_mut().find(|p| p.instance == instance).map(|p| p.ready = true).is_some()
    }

    /// Whether `instance` is running and has announced itself.
    pub fn is_ready(&self, instance: InstanceId) -> bool {
        self.procs.iter().any(|p| p.instance == instance && p.ready)
    }

    /// Whether `instance` is among the processes not seen to exit.
    pub fn is_running(&self, instance: InstanceId) -> bool {
        self.procs.iter().any(|p| p.instance == instance)
    }

    /// The role of a running instance.
    pub fn role_of(&self, instance: InstanceId) -> Option<Role> {
        self.procs.iter().find(|p| p.instance == instance).map(|p| p.role)
    }

    /// How long ago `instance` was started.
    pub fn age(&self, instance: InstanceId) -> Option<Duration> {
        self.procs.iter().find(|p| p.instance == instance).map(|p| p.started.elapsed())
    }

    /// Reaps every process that has exited since the last call.
    pub fn exited(&mut self) -> Vec<Exit> {
        let mut exits = Vec::new();
        self.procs.retain_mut(|p| {
            let status = match &mut p.handle {
                Handle::Child(child) => match child.try_wait() {
                    Ok(Some(status)) => Some(Some(status)),
                    _ => None,
                },
                Handle::Attached(pid) => bus::process::has_ended(*pid).then_some(None),
            };
            match status {
                Some(status) => {
                    exits.push(Exit { role: p.role, instance: p.instance, status });
                    false
                }
                None => true,
            }
        });
        exits
    }

    /// Every process not seen to exit: role, instance, pid, whether it announced itself.
    pub fn list(&self) -> impl Iterator<Item = (Role, InstanceId, u32, bool)> + '_ {
        self.procs.iter().map(|p| {
            let pid = match &p.handle {
                Handle::Child(child) => child.id(),
                Handle::Attached(pid) => *pid,
            };
            (p.role, p.instance, pid, p.ready)
        })
    }

    /// Whether process `pid` is `instance`'s own: the child the supervisor started for it or a
    /// descendant of that child (a controller started through `sh -c` or a launcher), or the
    /// attached process itself.
    pub fn owns(&self, instance: InstanceId, pid: u32) -> bool {
        self.procs.iter().filter(|p| p.instance == instance).any(|p| match &p.handle {
            Handle::Child(child) => {
                let known = pid == child.id() || p.descendants.borrow().contains(&pid);
                let found = !known && bus::process::descends_from(pid, child.id());
                if found {
                    p.descendants.borrow_mut().push(pid);
                }
                known || found
            }
            Handle::Attached(attached) => pid == *attached,
        })
    }

    /// The process id of `instance`, if it runs.
    pub fn pid_of(&self, instance: InstanceId) -> Option<u32> {
        self.list().find(|(_, id, ..)| *id == instance).map(|(_, _, pid, _)| pid)
    }

    /// SIGKILLs `instance` and reaps it: a child through its handle; an attached process only
    /// if [`bus::process::may_signal`] allows it (else it is only forgotten, with a warning).
    pub fn kill(&mut self, instance: InstanceId) -> Option<Exit> {
        self.end(instance, Duration::ZERO)
    }

    /// Ends `instance`, which hung: a child and its descendants that published for it get
    /// SIGUSR2 first and up to `grace` to exit (a Python controller prints the stack of where
    /// it hung, see the `ballbot` package; SIGUSR2 ends any process that does not handle it; iceoryx2 takes SIGUSR1),
    /// then SIGKILL, as [`Procs::end`].
    pub fn end_hung(&mut self, instance: InstanceId, grace: Duration) -> Option<Exit> {
        let p = self.procs.iter().find(|p| p.instance == instance)?;
        if let Handle::Child(child) = &p.handle {
            let me = std::process::id();
            let descendants = p.descendants.borrow();
            let ours = descendants.iter().filter(|pid| bus::process::descends_from(**pid, me));
            for pid in std::iter::once(&child.id()).chain(ours) {
                // SAFETY: a plain system call on this process's own child or its descendant.
                unsafe { libc::kill(*pid as libc::pid_t, libc::SIGUSR2) };
            }
        }
        self.end(instance, grace)
    }

    /// Gives `instance` (a child that reported its failure) up to `grace` to exit by itself,
    /// so that it can print why (a Python traceback), then SIGKILLs it; reaps it.
    pub fn end(&mut self, instance: InstanceId, grace: Duration) -> Option<Exit> {
        let index = self.procs.iter().position(|p| p.instance == instance)?;
        let p = self.procs.remove(index);
        let status = match p.handle {
            Handle::Child(mut child) => {
                let start = Instant::now();
                while start.elapsed() < grace && matches!(child.try_wait(), Ok(None)) {
                    std::thread::sleep(Duration::from_millis(2));
                }
                let _ = child.kill();
                Some(child.wait().ok()?)
            }
            Handle::Attached(pid) => {
                match bus::process::may_signal(pid) {
                    // SAFETY: a plain system call on one live process of this user, outside
                    // this process group, whose pid iceoryx2 recorded for its join.
                    Ok(()) => unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) },
                    Err(why) => {
                        eprintln!("warning: not signalling attached controller {instance}: {why}");
                        0
                    }
                };
                None
            }
        };
        Some(Exit { role: p.role, instance, status })
    }

    /// Counts one more restart of `role`, whose process ended because of `cause`; fails once
    /// the budget is used up, quoting that last cause.
    pub fn charge_restart(&mut self, role: Role, step: u64, cause: &str) -> Result<u32> {
        let count = match self.restarts.iter_mut().find(|(r, _)| *r == role) {
            Some((_, n)) => n,
            None => {
                self.restarts.push((role, 0));
                &mut self.restarts.last_mut().expect("pushed").1
            }
        };
        *count += 1;
        if *count > self.max_restarts {
            bail!(
                "giving up at step {step}: the {} process failed {} times, more than \
                 timing.max_restarts = {}; the last time: {cause}",
                role.name(),
                *count,
                self.max_restarts
            );
        }
        Ok(*count)
    }

    /// Restarts used by `role` so far.
    pub fn restarts(&self, role: Role) -> u32 {
        self.restarts.iter().find(|(r, _)| *r == role).map_or(0, |(_, n)| *n)
    }

    /// The restart budget per role.
    pub fn max_restarts(&self) -> u32 {
        self.max_restarts
    }

    /// Waits up to `timeout` for every process to exit on its own, then kills the rest.
    pub fn join(&mut self, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while !self.procs.is_empty() && Instant::now() < deadline {
            self.exited();
            std::thread::sleep(Duration::from_millis(2));
        }
        for p in &mut self.procs {
            // An attached process is the user's: it was told to stop and is left alone.
            if let Handle::Child(child) = &mut p.handle {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
        self.procs.clear();
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        self.join(Duration::ZERO);
    }
}
