//! Removing what SIGKILLed processes left in shared memory, so that a new run (or a restarted
//! component) starts cleanly.

use std::collections::HashSet;
use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::{Node, NodeCleanupFailure, NodeState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as StaticPattern;

use crate::bells;
use crate::error::{BusError, ipc};
use crate::run_id::{NAME_ROOT, run_prefix_of};

/// How long [`cleanup_stale_nodes`] waits for another process already cleaning up a dead node.
const CLEANUP_WAIT: Duration = Duration::from_secs(2);

/// What [`cleanup_stale_nodes`] removed, and the doorbell pages it left in place.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes (of any iceoryx2 user) whose ports, node files and service memberships are
    /// removed (by this call, or by another process while this call waited).
    pub dead_nodes: usize,
    /// Dead nodes that could not be removed (no permission, other iceoryx2 version, or another
    /// process still cleaning them up after the wait).
    pub failed_nodes: usize,
    /// Services of this project's runs that no live process uses any more but whose static
    /// config survived (a process killed while creating a service: iceoryx2 issue 1584).
    pub orphan_services: usize,
    /// Doorbell pages ([`crate::bells`]) of runs without a live process, removed.
    pub orphan_pages: usize,
    /// Doorbell pages of runs without a live process that were left in place (each also
    /// reported on stderr): another user's, or ones the system would not let this one remove.
    pub skipped_pages: Vec<SkippedPage>,
}

/// A doorbell page that [`cleanup_stale_nodes`] left in place.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedPage {
    /// The page's path.
    pub path: PathBuf,
    /// Why it was left (e.g. `it is owned by uid 1001, not by this user (uid 1000)`).
    pub reason: String,
}

/// Removes the stale resources of every dead iceoryx2 node, then every orphaned service and
/// doorbell page of a run that has no live process. The supervisor calls it before a run and
/// before restarting a crashed component.
///
/// Safe while other runs start or go on: a run's node exists before its services and its page
/// (its supervisor's [`Bus::open`](crate::Bus::open) creates the node first), and the services
/// and pages of runs with a live node are never touched. For that, both are listed *before*
/// the live runs: a service or page seen in the first listing was created after its run's
/// node, so that node shows up in the later listing of live runs unless its process has died
/// since. (Listed the other way round, a run that starts between the two listings would have
/// its page removed while it runs, and its processes would ring different pages.)
///
/// Only this user's pages are removed; any other, or one the system will not remove, is left
/// in place with a warning on stderr and listed in [`CleanupReport::skipped_pages`], so that
/// a page another user planted never stops a run from starting.
pub fn cleanup_stale_nodes() -> Result<CleanupReport, BusError> {
    crate::bus::quiet_iceoryx2();
    let mut report = CleanupReport::default();
    let config = crate::iceoryx2_config();

    let mut dead = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(ipc("list nodes", "all"))?;
    for view in dead {
        // Blocking: a node another process (or thread) is cleaning up is gone when this returns.
        match view.blocking_remove_stale_resources(CLEANUP_WAIT) {
            Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => report.dead_nodes += 1,
            Err(_) => report.failed_nodes += 1,
        }
    }

    // Services and pages first, live runs second (see the doc above).
    let pages = bells::list_pages();
    let candidates = unused_services(config)?;
    let live = live_runs(config)?;
    let is_live = |run: &str| live.contains(&format!("{NAME_ROOT}/{run}/"));
    let orphans: Vec<_> = candidates
        .into_iter()
        .filter(|(name, _)| run_prefix_of(name.as_str()).is_some_and(|p| !live.contains(p)))
        .collect();
    if !orphans.is_empty() {
        let node = NodeBuilder::new()
            .config(config)
            .create::<ipc::Service>()
            .map_err(ipc("create node", "cleanup"))?;
        for (name, pattern) in orphans {
            // SAFETY: no live process of this service's run exists and no live node is
            // registered at the service, so no one uses it.
            if unsafe { node.force_remove_service(&name, pattern) }
                .map_err(ipc("remove orphaned service", name.as_str()))?
            {
                report.orphan_services += 1;
            }
        }
    }
    for (name, _) in pages.into_iter().filter(|(_, run)| !is_live(run)) {
        match bells::remove_if_mine(&name) {
            Ok(removed) => report.orphan_pages += usize::from(removed),
            Err(reason) => {
                let path = bells::path_of(&name);
                eprintln!(
                    "warning: leaving the doorbell page {} in place: {reason}",
                    path.display()
                );
                report.skipped_pages.push(SkippedPage { path, reason });
            }
        }
    }
    Ok(report)
}

/// This project's services (publish-subscribe, and the event services that earlier versions
/// created for wake-ups) with no live node registered.
fn unused_services(config: &Config) -> Result<Vec<(ServiceName, MessagingPattern)>, BusError> {
    let mut found = Vec::new();
    ipc::Service::list(config, |service| {
        let name = service.static_details.name();
        let unused = service
            .dynamic_details
            .as_ref()
            .is_none_or(|d| d.nodes.iter().all(|n| !matches!(n, NodeState::Alive(_))));
        let pattern = match service.static_details.messaging_pattern() {
            StaticPattern::PublishSubscribe(_) => Some(MessagingPattern::PublishSubscribe),
            StaticPattern::Event(_) => Some(MessagingPattern::Event),
            _ => None,
        };
        if let Some(pattern) = pattern.filter(|_| unused && name.as_str().starts_with(NAME_ROOT)) {
            found.push((*name, pattern));
        }
        CallbackProgression::Continue
    })
    .map_err(ipc("list services", "all"))?;
    Ok(found)
}

/// The name prefixes (`ballbot/<run_id>/`) of runs with at least one live node.
fn live_runs(config: &Config) -> Result<HashSet<String>, BusError> {
    let mut live = HashSet::new();
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state
            && let Some(prefix) =
                view.details().as_ref().and_then(|d| run_prefix_of(d.name().as_str()))
        {
            live.insert(prefix.to_owned());
        }
        CallbackProgression::Continue
    })
    .map_err(ipc("list nodes", "all"))?;
    Ok(live)
}
