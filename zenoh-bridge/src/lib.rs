//! # zenoh-bridge
//!
//! Remote stepping of clutch-env environments over [Zenoh](https://zenoh.io): the
//! `clutch-zenoh-server` ([`server`]), its versioned wire protocol ([`protocol`], specified in
//! `PROTOCOL.md`) and a Rust client ([`client`]). The environment logic is env-core's
//! [`VecEnv`](env_core::VecEnv): this crate only converts.
#![warn(missing_docs)]

pub mod args;
pub mod client;
pub mod local;
pub mod protocol;
pub mod server;

pub use client::{Client, ClientError, RemoteEnv};
pub use protocol::{ErrorCode, MsgType, ProtoError, StepReply};
pub use server::{default_zenoh_config, Limits, Server, ServerOptions};
