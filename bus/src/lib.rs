//! Zero-copy sample types, per-run service names and the generic iceoryx2 node loop.

pub mod samples;
