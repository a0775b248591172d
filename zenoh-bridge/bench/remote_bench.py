"""Python-side benchmark of clutch_env.remote: step round trip of RemoteVectorEnv (median,
p99) for N = 1, 64, 1024 envs beside the local ClutchVectorEnv step, measured interleaved in
the same run, and env steps/s with one and two servers. (The comparison with a bare Zenoh
get/reply is the Rust benchmark, benches/roundtrip.rs.)

    .venv/bin/python zenoh-bridge/bench/remote_bench.py [--quick]

Starts its own servers (target/release/clutch-zenoh-server, build it first) on free
127.0.0.1 ports.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
import clutch_env  # noqa: E402

_SRC = ROOT / "env-py" / "python" / "clutch_env"
clutch_env.__path__.insert(0, str(_SRC))
from clutch_env import remote  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(name: str) -> tuple[subprocess.Popen, str]:
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    binary = ROOT / "target" / "release" / "clutch-zenoh-server"
    p = subprocess.Popen([str(binary), "--listen", ep, "--name", name, "--log", "warn"])
    deadline = time.monotonic() + 20
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return p, ep
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def stats(v: list[float]) -> tuple[float, float]:
    a = np.sort(np.array(v))
    return float(np.median(a)), float(a[int(round(0.99 * (len(a) - 1)))])


def main() -> None:
    quick = "--quick" in sys.argv
    opts = dict(time_limit=1.5, threads=1)
    procs = []
    try:
        pa, ea = start("py-a")
        pb, eb = start("py-b")
        procs += [pa, pb]
        print("## Python client: step round trip [µs] (median / p99)\n")
        print("| envs | RemoteVectorEnv.step | local ClutchVectorEnv.step | remote − local (median) |")
        print("|---|---|---|---|")
        for n in (1, 64, 1024):
            k = 30 if quick else {1: 3000, 64: 2000, 1024: 500}[n]
            r = remote.RemoteVectorEnv([ea], n, **opts)
            l = clutch_env.ClutchVectorEnv(n, **opts)
            r.reset(seed=0)
            l.reset(seed=0)
            a = np.zeros((n, 1), np.float32)
            rt, lt = [], []
            for i in range(k + k // 10):
                t = time.perf_counter()
                r.step(a)
                x = time.perf_counter() - t
                t = time.perf_counter()
                l.step(a)
                y = time.perf_counter() - t
                if i >= k // 10:
                    rt.append(x * 1e6)
                    lt.append(y * 1e6)
            (rm, rp), (lm, lp) = stats(rt), stats(lt)
            print(f"| {n} | {rm:.0f} / {rp:.0f} | {lm:.0f} / {lp:.0f} | {rm - lm:.0f} |")
            r.close()
        print("\n## Python client: env steps/s, 1024 envs, one stepping thread per session\n")
        print("| servers | vector steps/s | env steps/s |")
        print("|---|---|---|")
        for eps in ([ea], [ea, eb]):
            r = remote.RemoteVectorEnv(eps, 1024, **opts)
            r.reset(seed=0)
            a = np.zeros((1024, 1), np.float32)
            for _ in range(10):
                r.step(a)
            t, steps = time.perf_counter(), 0
            while time.perf_counter() - t < (0.3 if quick else 10.0) and steps < 100_000:
                r.step(a)
                steps += 1
            rate = steps / (time.perf_counter() - t)
            print(f"| {len(eps)} | {rate:.0f} | {rate * 1024:.3e} |")
            r.close()
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=10)


if __name__ == "__main__":
    main()
