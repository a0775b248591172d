//! Zenoh bridge: not built yet (see the Zenoh bridge issue).
