//! The component processes of a run: starting them (with a catch-up history on stdin), noticing
//! when they exit, killing them, and the restart budget.

use crate::affinity::CpuMask;
use crate::roles::Role;
use anyhow::{Context, Result, bail};
use bus::RunId;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// One started process.
struct Proc {
    role: Role,
    instance: u64,
    child: Child,
    ready: bool,
    started: Instant,
}

/// A process that has exited.
#[derive(Clone, Debug)]
pub struct Exit {
    /// Its role.
    pub role: Role,
    /// Its instance id.
    pub instance: u64,
    /// How it ended.
    pub status: ExitStatus,
}

impl Exit {
    /// `exited with code 2`, `killed by signal 9`.
    pub fn describe(&self) -> String {
        use std::os::unix::process::ExitStatusExt;
        match (self.status.code(), self.status.signal()) {
            (Some(code), _) => format!("exited with code {code}"),
            (None, Some(signal)) => format!("killed by signal {signal}"),
            (None, None) => "ended".to_owned(),
        }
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
    /// Extra arguments per role (tests).
    pub extra_args: Vec<(Role, Vec<String>)>,
    /// The CPU of the lockstep, which every process pins itself to once it has joined (see
    /// [`crate::affinity`]), and the mask it starts with (the supervisor's before pinning).
    pub lockstep_cpu: Option<(usize, CpuMask)>,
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

    /// Starts `ballbot node <role>` as `instance`, with `law` for a controller and `catch_up`
    /// written to its stdin (see `catch_up`).
    pub fn spawn(
        &mut self,
        role: Role,
        instance: u64,
        law: Option<&str>,
        catch_up: Option<Vec<u8>>,
    ) -> Result<()> {
        let l = &self.launcher;
        let mut command = std::process::Command::new(&l.exe);
        command
            .args(["node", role.name(), "--run-id", l.run.as_str()])
            .args(["--instance", &instance.to_string()])
            .arg("--scenario")
            .arg(&l.scenario);
        if let Some(law) = law {
            command.args(["--law", law]);
        }
        if catch_up.is_some() {
            command.arg("--catch-up");
        }
        if let Some((cpu, mask)) = &l.lockstep_cpu {
            command.args(["--cpu", &cpu.to_string()]);
            mask.apply_to_child(&mut command);
        }
        for (r, args) in &l.extra_args {
            if *r == role {
                command.args(args);
            }
        }
        command.stdin(if catch_up.is_some() { Stdio::piped() } else { Stdio::null() });
        let mut child = command.spawn().with_context(|| {
            format!("starting the {} process ({})", role.name(), l.exe.display())
        })?;
        if let (Some(bytes), Some(mut stdin)) = (catch_up, child.stdin.take()) {
            // A thread, so that a large history never blocks the supervisor; a child that dies
            // before reading it is noticed as an exit.
            std::thread::spawn(move || {
                let _ = stdin.write_all(&bytes);
            });
        }
        self.procs.push(Proc { role, instance, child, ready: false, started: Instant::now() });
        Ok(())
    }

    /// Marks `instance` as ready (its ComponentStart event arrived); false if it is unknown.
    pub fn mark_ready(&mut self, instance: u64) -> bool {
        self.procs.iter_mut().find(|p| p.instance == instance).map(|p| p.ready = true).is_some()
    }

    /// Whether `instance` is running and has announced itself.
    pub fn is_ready(&self, instance: u64) -> bool {
        self.procs.iter().any(|p| p.instance == instance && p.ready)
    }

    /// Whether `instance` is among the processes not seen to exit.
    pub fn is_running(&self, instance: u64) -> bool {
        self.procs.iter().any(|p| p.instance == instance)
    }

    /// The role of a running instance.
    pub fn role_of(&self, instance: u64) -> Option<Role> {
        self.procs.iter().find(|p| p.instance == instance).map(|p| p.role)
    }

    /// How long ago `instance` was started.
    pub fn age(&self, instance: u64) -> Option<Duration> {
        self.procs.iter().find(|p| p.instance == instance).map(|p| p.started.elapsed())
    }

    /// Reaps every process that has exited since the last call.
    pub fn exited(&mut self) -> Vec<Exit> {
        let mut exits = Vec::new();
        self.procs.retain_mut(|p| match p.child.try_wait() {
            Ok(Some(status)) => {
                exits.push(Exit { role: p.role, instance: p.instance, status });
                false
            }
            _ => true,
        });
        exits
    }

    /// SIGKILLs `instance` and reaps it.
    pub fn kill(&mut self, instance: u64) -> Option<Exit> {
        let index = self.procs.iter().position(|p| p.instance == instance)?;
        let mut p = self.procs.remove(index);
        let _ = p.child.kill();
        let status = p.child.wait().ok()?;
        Some(Exit { role: p.role, instance, status })
    }

    /// Counts one more restart of `role`; fails once the budget is used up.
    pub fn charge_restart(&mut self, role: Role, step: u64) -> Result<u32> {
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
                 timing.max_restarts = {}",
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
            let _ = p.child.kill();
            let _ = p.child.wait();
        }
        self.procs.clear();
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        self.join(Duration::ZERO);
    }
}
