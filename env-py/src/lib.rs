//! Python bindings for `clutch_env`: not built yet (see the Python package issue).
