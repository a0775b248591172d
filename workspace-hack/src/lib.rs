//! No code: a dependency of every workspace member that unifies the features of shared
//! dependencies, so that `cargo run`, `cargo test`, `make build` and `pip install ./env-py`
//! share one build (see this crate's `Cargo.toml`).
