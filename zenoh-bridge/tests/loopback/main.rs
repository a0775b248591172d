//! End-to-end tests of the server and the Rust client over loopback TCP.
//!
//! One test binary with a module per concern: every binary links Zenoh, so one link instead
//! of six keeps the release build of `make test` short.

mod common;

mod attacker;
mod auth;
mod kill_restart;
mod malformed;
mod oversized;
mod remote_vs_local;
mod replay;
mod sessions;
mod sharding;
mod soak;
