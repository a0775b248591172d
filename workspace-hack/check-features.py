#!/usr/bin/env python3
"""Which dependencies a command builds with other features than `cargo test --workspace`.

Usage: python3 workspace-hack/check-features.py        (from the repository root)

For each command below, compares the units cargo would build (`--unit-graph`, read through
`RUSTC_BOOTSTRAP=1` because the flag is unstable; nothing is built) with those of the test
build, and prints every dependency whose feature set differs. Add the missing features to
workspace-hack/Cargo.toml until only pyo3's `extension-module` (the wheel's own) is left.
"""
import json
import os
import subprocess

REFERENCE = ["test", "--release", "--workspace", "--all-targets", "--no-run"]
COMMANDS = {
    "make build": ["build", "--release", "--workspace", "--bins"],
    "cargo run -p baselines --bin clutch-sim": ["build", "--release", "-p", "baselines", "--bin", "clutch-sim"],
    "cargo run -p zenoh-bridge": ["build", "--release", "-p", "zenoh-bridge", "--bin", "clutch-zenoh-server"],
    "pip install ./env-py": ["build", "--release", "-p", "env-py", "--lib", "--features", "extension-module"],
}


def units(args: list[str]) -> dict[tuple, set]:
    """(package, target, mode, host or target) → the feature sets cargo would build it with."""
    out = subprocess.run(["cargo", *args, "--unit-graph", "-Z", "unstable-options"],
                         env=dict(os.environ, RUSTC_BOOTSTRAP="1"), check=True,
                         capture_output=True, text=True).stdout
    found: dict[tuple, set] = {}
    for u in json.loads(out)["units"]:
        # Build scripts and proc macros build at opt-level 0 (release's build-override).
        side = "host" if u["profile"]["opt_level"] == "0" else "target"
        key = (u["pkg_id"].split("#")[-1], u["target"]["name"], u["mode"], side)
        found.setdefault(key, set()).add(tuple(sorted(u["features"])))
    return found


def main() -> None:
    reference = units(REFERENCE)
    for name, args in COMMANDS.items():
        differ = [(k, v) for k, v in sorted(units(args).items())
                  if k in reference and not v <= reference[k]]
        print(f"{name}: {len(differ)} unit(s) with other features")
        for (pkg, target, mode, side), features in differ:
            print(f"  {pkg} ({target}, {mode}, {side}): {sorted(features)}"
                  f" | test build: {sorted(reference[(pkg, target, mode, side)])}")


if __name__ == "__main__":
    main()
