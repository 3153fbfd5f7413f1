//! The pages' files in `/dev/shm`: their names (`ballbot.<run>.<token>.bells`), the checks
//! an open page file must pass, and listing and removing them (see the module documentation
//! of [`crate::bells`]).

use std::ffi::CString;
use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use super::PAGE_BYTES;
use crate::error::BusError;
use crate::run_id::{NAME_ROOT, RunId};

/// Where POSIX shared memory lives on Linux: the directory of the pages.
pub(super) const SHM_DIR: &str = "/dev/shm";

/// Suffix of a page's file name.
pub(super) const SUFFIX: &str = ".bells";

/// Hex digits of a page's token.
pub(super) const TOKEN_DIGITS: usize = 16;

/// The file name of `run`'s page with token `token` (`ballbot.<run>.<token>.bells`).
pub(super) fn file_name(run: &RunId, token: u64) -> String {
    format!("{NAME_ROOT}.{}.{token:0width$x}{SUFFIX}", run.as_str(), width = TOKEN_DIGITS)
}

/// The run and token of a page's file name: `ballbot.<run>.<token>.bells`, or (no token) the
/// `ballbot.<run>.bells` of earlier versions.
pub(super) fn parse(name: &str) -> Option<(&str, Option<&str>)> {
    let middle = name.strip_prefix(NAME_ROOT)?.strip_prefix('.')?.strip_suffix(SUFFIX)?;
    let (run, token) = match middle.split_once('.') {
        Some((run, token)) => (run, Some(token)),
        None => (middle, None),
    };
    let hex = |t: &str| {
        t.len() == TOKEN_DIGITS && t.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'))
    };
    (RunId::new(run).is_ok() && token.is_none_or(hex)).then_some((run, token))
}

/// The run of a page's file name (of this version or an earlier one), if it is one.
pub(crate) fn run_of_file(name: &str) -> Option<&str> {
    parse(name).map(|(run, _)| run)
}

/// Whether `name` is the file name of a page of `run` of this version (with a token).
pub(super) fn is_page_of(name: &str, run: &RunId) -> bool {
    parse(name).is_some_and(|(r, token)| r == run.as_str() && token.is_some())
}

/// The path of the page file `name`.
pub(crate) fn path_of(name: &str) -> PathBuf {
    Path::new(SHM_DIR).join(name)
}

pub(super) fn doorbell_error(action: &'static str, name: &str, e: io::Error) -> BusError {
    BusError::Doorbell { action, path: path_of(name), source: e }
}

/// This process's effective user id: the owner of the files it creates.
pub(super) fn my_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// Why a file owned by `uid` is not this user's, if it is not.
pub(super) fn not_mine(uid: u32) -> Option<String> {
    let me = my_uid();
    (uid != me).then(|| format!("it is owned by uid {uid}, not by this user (uid {me})"))
}

/// What is wrong with the open page file `stat` describes (see the module doc), if anything.
pub(super) fn check(stat: &libc::stat) -> Result<(), String> {
    if stat.st_mode & libc::S_IFMT != libc::S_IFREG {
        return Err("it is not a regular file".to_owned());
    }
    if let Some(why) = not_mine(stat.st_uid) {
        return Err(why);
    }
    if stat.st_mode & 0o022 != 0 {
        return Err(format!("other users may write it (mode {:o})", stat.st_mode & 0o777));
    }
    if stat.st_nlink != 1 {
        return Err(format!("it has {} hard links, not 1", stat.st_nlink));
    }
    if stat.st_size != PAGE_BYTES as libc::off_t {
        return Err(format!("it has {} bytes, not {PAGE_BYTES}", stat.st_size));
    }
    Ok(())
}

/// Opens the page file `name` for reading and writing, never through a symbolic link, with
/// the extra `flags` (`O_CREAT | O_EXCL` to create it).
pub(super) fn open_file(name: &str, flags: libc::c_int) -> io::Result<OwnedFd> {
    let path = CString::new(path_of(name).as_os_str().as_bytes()).expect("no NUL in page names");
    let flags = libc::O_RDWR | libc::O_NOFOLLOW | libc::O_CLOEXEC | flags;
    // SAFETY: a valid C string; the mode is read only with O_CREAT.
    let fd = unsafe { libc::open(path.as_ptr(), flags, 0o600 as libc::c_uint) };
    if fd < 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: `fd` was just opened and nothing else owns it.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Opens the existing page file `name` and checks it; its file and its status.
pub(super) fn open_checked(name: &str) -> Result<(OwnedFd, libc::stat), BusError> {
    let fd = open_file(name, 0).map_err(|e| doorbell_error("open", name, e))?;
    // SAFETY: `stat` is plain data, valid when zeroed, and filled in by the call.
    let mut stat: libc::stat = unsafe { std::mem::zeroed() };
    // SAFETY: `fd` is open and `stat` is writable.
    if unsafe { libc::fstat(fd.as_raw_fd(), &mut stat) } != 0 {
        return Err(doorbell_error("inspect", name, io::Error::last_os_error()));
    }
    check(&stat).map_err(|problem| BusError::BadPage { path: path_of(name), problem })?;
    Ok((fd, stat))
}

/// Removes the page file `/dev/shm/<name>` (nothing if it is gone already).
pub(super) fn remove_file(name: &str) -> io::Result<()> {
    match std::fs::remove_file(path_of(name)) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// The file names of every page (of this version or an earlier one) in `/dev/shm`, with their
/// runs; none if the directory cannot be read.
pub(crate) fn list_pages() -> Vec<(String, String)> {
    let Ok(dir) = std::fs::read_dir(SHM_DIR) else { return Vec::new() };
    dir.flatten()
        .filter_map(|entry| {
            let name = entry.file_name().into_string().ok()?;
            let run = run_of_file(&name)?.to_owned();
            Some((name, run))
        })
        .collect()
}

/// Removes the page file `name` if it is this user's: whether it was there, or why it is left
/// in place (another user's, or the system refused).
pub(crate) fn remove_if_mine(name: &str) -> Result<bool, String> {
    let meta = match std::fs::symlink_metadata(path_of(name)) {
        Ok(meta) => meta,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(format!("it cannot be inspected: {e}")),
    };
    if let Some(why) = not_mine(meta.uid()) {
        return Err(why);
    }
    match std::fs::remove_file(path_of(name)) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(format!("it cannot be removed: {e}")),
    }
}

/// 64 random bits from the kernel (`getrandom`).
pub(super) fn random_token() -> io::Result<u64> {
    let mut bytes = [0u8; 8];
    loop {
        // SAFETY: the kernel writes at most `bytes.len()` bytes into `bytes`.
        let n = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
        if n == bytes.len() as isize {
            return Ok(u64::from_ne_bytes(bytes));
        }
        let e = io::Error::last_os_error();
        if n >= 0 {
            return Err(io::Error::other("getrandom returned too few bytes"));
        } else if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}
