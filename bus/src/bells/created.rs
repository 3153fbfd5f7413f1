//! The pages this process created (as the supervisor of their runs) and has not removed.

use std::sync::Mutex;

use crate::run_id::RunId;

/// The pages this process created (as the supervisor of their runs) and has not removed: run
/// id and file name, oldest first.
static CREATED: Mutex<Vec<(RunId, String)>> = Mutex::new(Vec::new());

/// The pages this process created, locked (a panic elsewhere leaves the list usable).
pub(super) fn created() -> std::sync::MutexGuard<'static, Vec<(RunId, String)>> {
    CREATED.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The file name of the page this process created for `run` (as its supervisor) and has not
/// removed, the newest if several: what the supervisor passes in [`PAGE_ENV`](super::PAGE_ENV) to the
/// processes it starts.
pub fn created_page(run: &RunId) -> Option<String> {
    created().iter().rev().find(|(r, _)| r == run).map(|(_, name)| name.clone())
}
