//! Baseline controllers: not built yet (see the baselines issue).
