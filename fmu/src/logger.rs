//! The importer's logger (`fmi3LogMessageCallback`) and which log categories are on.
//!
//! Errors and warnings are reported unless `fmi3SetDebugLogging` switched their category off;
//! `logEvents` (mode changes) only while debug logging is on (`loggingOn` at instantiation, or
//! `fmi3SetDebugLogging`).

use crate::description::LOG_CATEGORIES;
use std::ffi::{CString, c_char, c_int, c_void};

/// `fmi3LogMessageCallback`.
pub type LogMessageCallback = Option<
    unsafe extern "C" fn(
        environment: *mut c_void,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
    ),
>;

/// A log category of [`LOG_CATEGORIES`], by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// `logStatusError`.
    Error = 0,
    /// `logStatusWarning`.
    Warning = 1,
    /// `logEvents`.
    Events = 2,
}

/// The `fmi3Status` a category reports with.
fn status_of(category: Category) -> c_int {
    match category {
        Category::Error => crate::exports::ERROR,
        Category::Warning => crate::exports::WARNING,
        Category::Events => crate::exports::OK,
    }
}

/// The logger of one instance.
#[derive(Debug)]
pub struct Logger {
    environment: *mut c_void,
    callback: LogMessageCallback,
    instance_name: String,
    enabled: [bool; LOG_CATEGORIES.len()],
}

impl Logger {
    /// The logger of instance `instance_name`, with debug logging `logging_on`.
    pub fn new(
        environment: *mut c_void,
        callback: LogMessageCallback,
        instance_name: String,
        logging_on: bool,
    ) -> Self {
        Self { environment, callback, instance_name, enabled: [true, true, logging_on] }
    }

    /// `fmi3SetDebugLogging`: switches `categories` (every category when empty) on or off; an
    /// unknown name is refused.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; LOG_CATEGORIES.len()];
            return Ok(());
        }
        for name in categories {
            let index =
                LOG_CATEGORIES.iter().position(|(known, _)| known == name).ok_or_else(|| {
                    let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                    format!("unknown log category {name:?}; this FMU has {known:?}")
                })?;
            self.enabled[index] = on;
        }
        Ok(())
    }

    /// Reports `message` under `category`, if the importer gave a logger and the category is on.
    pub fn log(&self, category: Category, message: &str) {
        let Some(callback) = self.callback else { return };
        if !self.enabled[category as usize] {
            return;
        }
        let text = format!("{}: {message}", self.instance_name);
        // Interior NULs (none of our messages has one) would cut the C string: drop them.
        let text = CString::new(text.replace('\0', "")).unwrap_or_default();
        let name = CString::new(LOG_CATEGORIES[category as usize].0).unwrap_or_default();
        // SAFETY: the importer gave this callback and environment for this instance's lifetime;
        // both strings are NUL-terminated and live across the call.
        unsafe { callback(self.environment, status_of(category), name.as_ptr(), text.as_ptr()) };
    }
}
