"""Benchmark of issue 36's replay flood: a victim steps a RemoteVectorEnv of 16 envs while a
local attacker (another process with its own Zenoh session on the server's endpoint, a
``clutch/**`` queryable) replays every request it sniffs 10 times at once: the flood of the
latest request at 10× the client's rate. Reported: the victim's step round trip (median, p99) without and with the
flood, interleaved in rounds, its errors (``busy`` above all), and what the attacker got back
(protocol 3: nothing but ``replayed`` errors).

    .venv/bin/python zenoh-bridge/bench/replay_flood.py [--quick]

Starts its own server (target/release/clutch-zenoh-server, build it first) on a free
127.0.0.1 port.
"""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import zenoh

sys.path.insert(0, str(Path(__file__).resolve().parent))
from remote_bench import remote, start, stats  # noqa: E402


def attacker(endpoint: str, got: Counter, lock: threading.Lock):
    """The attacker's session and its queryable (declared, replaying, but off until
    ``on.set()``)."""
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    z = zenoh.open(c)
    on = threading.Event()
    seen: set[bytes] = set()
    todo: "queue.Queue[tuple[str, bytes, bytes] | None]" = queue.Queue()

    def keep(reply):
        if reply.ok is None:
            name = "zenoh error"
        else:
            b = reply.ok.payload.to_bytes()
            name = json.loads(b[32:]).get("error", "?") if b[6] == 0xFF else f"reply 0x{b[6]:02x}"
        with lock:
            got[name] += 1

    def sniff(q):
        att = q.attachment.to_bytes() if q.attachment is not None else b""
        if not on.is_set() or att in seen:  # its own replays reach it too
            return
        seen.add(att)
        todo.put((str(q.key_expr), q.payload.to_bytes() if q.payload is not None else b"", att))

    def replay():  # off Zenoh's threads: a get from a callback would wait on them
        while (job := todo.get()) is not None:
            key, payload, att = job
            for _ in range(10):
                z.get(key, keep, payload=payload, attachment=att,
                      consolidation=zenoh.ConsolidationMode.NONE)
                with lock:
                    got["sent"] += 1

    worker = threading.Thread(target=replay, daemon=True)
    worker.start()
    return z, z.declare_queryable("clutch/**", sniff), on, todo, worker


def attacker_process(endpoint: str) -> None:
    """The attacker: floods while its stdin says ``on``, prints what it got at EOF."""
    got: Counter = Counter()
    lock = threading.Lock()
    z, q, on, todo, worker = attacker(endpoint, got, lock)
    print("ready", flush=True)
    for line in sys.stdin:
        on.set() if line.strip() == "on" else on.clear()
        print("ok", flush=True)
    on.clear()
    todo.put(None)
    worker.join()
    time.sleep(1.0)  # the last replies to the replays
    with lock:
        print(json.dumps(dict(got)), flush=True)
    q.undeclare()
    z.close()


def main() -> None:
    if sys.argv[1:2] == ["--attacker"]:
        return attacker_process(sys.argv[2])
    quick = "--quick" in sys.argv
    rounds, per_round = (2, 100) if quick else (6, 1000)
    proc, ep = start("flood")
    att = subprocess.Popen([sys.executable, __file__, "--attacker", ep], stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True)
    assert att.stdout.readline().strip() == "ready"

    def flood(state: bool) -> None:
        att.stdin.write("on\n" if state else "off\n")
        att.stdin.flush()
        assert att.stdout.readline().strip() == "ok"

    try:
        n = 16
        r = remote.RemoteVectorEnv([ep], n, time_limit=1.5, threads=1)
        r.reset(seed=0)
        a = np.zeros((n, 1), np.float32)
        times: dict[bool, list[float]] = {False: [], True: []}
        errors: Counter = Counter()
        for _ in range(rounds):
            for flooded in (False, True):
                flood(flooded)
                for i in range(per_round + 20):
                    t = time.perf_counter()
                    try:
                        r.step(a)
                    except remote.RemoteError as e:
                        errors[getattr(e, "name", type(e).__name__)] += 1
                        continue
                    if i >= 20:
                        times[flooded].append((time.perf_counter() - t) * 1e6)
        flood(False)
        att.stdin.close()
        got = json.loads(att.stdout.readline())
        att.wait(timeout=30)
        r.close()
        (m0, p0), (m1, p1) = stats(times[False]), stats(times[True])
        print("## Replay flood (10 replays of every request), 16 envs: victim step [µs]\n")
        print("| run | steps | median | p99 |")
        print("|---|---|---|---|")
        print(f"| unflooded | {len(times[False])} | {m0:.0f} | {p0:.0f} |")
        print(f"| flooded | {len(times[True])} | {m1:.0f} | {p1:.0f} |")
        print(f"\np99 flooded / unflooded: {p1 / p0:.2f}")
        print(f"victim errors: {dict(errors) or 'none'}")
        sent = got.pop("sent", 0)
        print(f"replays sent: {sent} ({sent / len(times[True]):.1f} per flooded victim step)")
        print(f"attacker's replies: {got}")
    finally:
        if att.poll() is None:
            att.kill()
        proc.terminate()
        proc.wait(timeout=10)


if __name__ == "__main__":
    main()
