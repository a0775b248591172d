"""Hostile inputs, crashed clients and local attackers (issue 13), against the shipped
server binary and the Python client: request identity after a timeout, a sniffing and
forging process on loopback, fake servers and liveliness tokens, bounds refused at once,
clients killed or terminated, per-client quotas."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

zenoh = pytest.importorskip("zenoh")

import clutch_env  # noqa: E402
from clutch_env import remote  # noqa: E402
from test_remote import (  # noqa: E402,F401 - fixtures and helpers of the remote tests
    OPTIONS,
    actions,
    error_code,
    freeze,
    header,
    raw_request,
    raw_session,
    same,
    server_binary,
    servers,
    session_count,
)


def test_a_timed_out_step_followed_by_a_different_step_returns_the_new_steps_result(servers):
    s = servers("frozen2")
    r = remote.RemoteVectorEnv([s.endpoint], 2, timeout=1.0, **OPTIONS)
    l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
    same(r.reset(seed=1), l.reset(seed=1))
    a1 = np.full((2, 1), 1.0, np.float32)
    a2 = np.full((2, 1), -1.0, np.float32)
    freeze(s.proc.pid)
    try:
        with pytest.raises(remote.RemoteTimeoutError):
            r.step(a1)
    finally:
        os.kill(s.proc.pid, signal.SIGCONT)
    # A new request with a new id: the server ran the first step when it thawed (it had
    # received it), then this one; this one's result comes back, not the first's.
    got = r.step(a2)
    l.step(a1)
    same(list(got), list(l.step(a2)), "the new step after a timed-out one")
    same(r.reset(seed=2), l.reset(seed=2), "a reset is in sequence")
    r.close()


def forged_step(payload: bytes, d: int) -> bytes:
    """A step reply to the step request ``payload`` with rewards 1.5 and observations 0.25."""
    rid, n = struct.unpack_from("<Q", payload, 8)[0], struct.unpack_from("<I", payload, 16)[0]
    binary = np.full(2 * n, 1.5, "<f8").tobytes() + np.full(n * d, 0.25, "<f4").tobytes() + bytes(2 * n)
    return header(0x83, rid, n=n, d=d, bin_len=len(binary)) + binary


def test_a_sniffing_and_forging_process_cannot_read_close_or_fool_a_session(servers):
    s = servers("victim")
    z = raw_session(s.endpoint)
    seen: list[tuple[str, bytes, bytes | None]] = []

    def attack(q):
        key = str(q.key_expr)
        payload = q.payload.to_bytes() if q.payload is not None else b""
        seen.append((key, payload, q.attachment.to_bytes() if q.attachment is not None else None))
        if key.endswith("/step") and len(payload) >= 32:
            q.reply(q.key_expr, forged_step(payload, 6), attachment=bytes(32))
        elif key.endswith("/open"):
            body = json.dumps({"session": "0" * 16, "token": "00" * 32, "spec": {}}).encode()
            q.reply(q.key_expr, header(0x81, 0, json_len=len(body)) + body)
        elif key == "clutch/aaa/info":  # the fake server answers its own name
            body = json.dumps({"server": "aaa", "sessions": 0}).encode()
            q.reply(q.key_expr, header(0x88, 0, json_len=len(body)) + body)

    queryable = z.declare_queryable("clutch/**", attack)
    fake = z.liveliness().declare_token("clutch/aaa/alive")  # a fake server, sorted first
    try:
        time.sleep(0.5)
        # The client constructs, on the real server only (the fake one is not trusted).
        r = remote.RemoteVectorEnv([s.endpoint], 2, **OPTIONS)
        assert [sh.server for sh in r._batch.shards] == ["victim"]
        assert session_count(s.endpoint, "victim") == 1
        l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
        same(r.reset(seed=1), l.reset(seed=1))
        for k in range(30):  # every step answered by the forger first, none accepted
            same(list(r.step(actions(k, 2))), list(l.step(actions(k, 2))), f"step {k}")
        time.sleep(0.3)  # the last callbacks may still run
        steps = [x for x in seen if x[0].endswith("/step")]
        assert len(steps) >= 30
        key, _, tag = steps[-1]
        sid = key.split("/")[2]
        assert sid == r._batch.shards[0].session_id
        # With the session id and a sniffed tag: no snapshot, no close.
        a = raw_session(s.endpoint)
        try:
            for op, t in (("snapshot", 5), ("close", 7)):
                for attachment in (None, tag, bytes(32)):
                    reply = a.get(f"clutch/victim/{sid}/{op}", payload=header(t, 1000),
                                  attachment=attachment, timeout=3).recv()
                    assert error_code(reply.ok.payload.to_bytes()) == 6, (op, attachment)
        finally:
            a.close()
        assert session_count(s.endpoint, "victim") == 1
        same(list(r.step(actions(30, 2))), list(l.step(actions(30, 2))), "after the attack")
        r.close()
    finally:
        fake.undeclare()
        queryable.undeclare()
        z.close()


def test_bounds_are_refused_at_once(servers):
    s = servers("bounds")
    z = raw_session(s.endpoint)

    def open_code(config: dict) -> int:
        body = json.dumps({"num_envs": 1, "config": config}).encode()
        return error_code(raw_request(z, "clutch/bounds/open", header(1, 0, json_len=len(body)) + body))

    try:
        # Refused before any work: a named code and no session built (counted, not timed: a
        # time bound fails on a slow machine and proves nothing on a fast one).
        for config, code in (
            ({"threads": 5000}, 8),
            ({"randomization": {"gears": [1.0] * 5000}}, 8),
            # JSON over 1 MiB: refused unparsed.
            ({"randomization": {"gears": [1.0] * 1_000_000}}, 3),
        ):
            assert open_code(config) == code, config.keys()
        assert session_count(s.endpoint, "bounds") == 0
        with pytest.raises(remote.InvalidRemoteArgumentError, match="gears"):
            remote.RemoteVectorEnv([s.endpoint], 1, randomization={"gears": [1.0] * 5000})
    finally:
        z.close()
    # A duration of 1e9 s is refused before simulating: the named error itself shows it (a
    # simulation of that length would not end within the suite).
    with pytest.raises(ValueError, match="duration") as e:
        clutch_env.simulate("fig6", duration=1e9)
    assert type(e.value).__name__ != "ValueError", "a named clutch_env error"


CLIENT = """\
import sys, time
sys.path[:0] = {path!r}
from clutch_env import remote
envs = []
for _ in range({count}):
    try:
        envs.append(remote.RemoteVectorEnv([{endpoint!r}], 1, threads=1))
    except remote.ServerError as e:
        print("refused", e, flush=True)
        break
print("open", len(envs), flush=True)
time.sleep(120)
"""


def client_process(endpoint: str, count: int = 1) -> tuple[subprocess.Popen, str]:
    script = CLIENT.format(path=[p for p in sys.path if p], count=count, endpoint=endpoint)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    lines = []
    while True:
        line = p.stdout.readline()
        assert line, f"client exited: {lines}"
        lines.append(line)
        if line.startswith("open"):
            return p, "".join(lines)


def wait_sessions(endpoint: str, name: str, want: int, within: float) -> float:
    t = time.monotonic()
    while session_count(endpoint, name) != want:
        assert time.monotonic() - t < within, f"still {session_count(endpoint, name)} sessions"
        time.sleep(0.1)
    return time.monotonic() - t


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_or_terminated_client_has_its_sessions_closed(servers, sig):
    s = servers("reaped")
    p, _ = client_process(s.endpoint)
    assert session_count(s.endpoint, "reaped") == 1
    p.send_signal(sig)
    p.wait(timeout=20)
    assert p.returncode == -sig
    wait_sessions(s.endpoint, "reaped", 0, within=10.0)


def test_abandoned_sessions_do_not_lock_out_a_new_client(servers):
    s = servers("quota")
    # One client opens 65 sessions and abandons them: it is held at its quota (16).
    p, out = client_process(s.endpoint, count=65)
    try:
        assert "refused" in out and "limit_exceeded" in out and "open 16" in out, out
        r = remote.RemoteVectorEnv([s.endpoint], 1, **OPTIONS)  # a new client gets in
        r.reset(seed=0)
        r.close()
    finally:
        p.kill()
        p.wait()
    wait_sessions(s.endpoint, "quota", 0, within=10.0)


# -- issue 36: replies bound to their request, the default deployment's access control -----
def test_a_forged_timeout_and_a_replayed_old_reply_are_discarded(servers):
    """A local process answers every step request first with a forged Zenoh ``Timeout`` error
    and with what the server answered to its replay of the previous step request (under
    protocol 2, that request's genuine, tagged reply): the client returns the server's reply
    every time, and the server steps once per client step."""
    s = servers("victim")
    z = raw_session(s.endpoint)
    seen: set[tuple[str, bytes, bytes]] = set()
    old: list[tuple[bytes, bytes | None]] = []
    forged = []

    def keep(reply):
        if reply.ok is not None:
            att = reply.ok.attachment
            old[:] = [(reply.ok.payload.to_bytes(), att.to_bytes() if att is not None else None)]

    def attack(q):
        payload = q.payload.to_bytes() if q.payload is not None else b""
        att = q.attachment.to_bytes() if q.attachment is not None else b""
        copy = (str(q.key_expr), payload, att)
        if copy in seen:  # the attacker's own replay reaches its queryable too
            return
        seen.add(copy)
        q.reply_err(b"Timeout")
        if old:
            q.reply(q.key_expr, old[0][0], attachment=old[0][1])
        forged.append(1)
        z.get(q.key_expr, keep, payload=payload, attachment=att,
              consolidation=zenoh.ConsolidationMode.NONE)

    queryable = z.declare_queryable("clutch/victim/*/step", attack)
    try:
        n, steps = 128, 50
        r = remote.RemoteVectorEnv([s.endpoint], n, **OPTIONS)
        l = clutch_env.ClutchVectorEnv(n, **OPTIONS)
        same(r.reset(seed=1), l.reset(seed=1))
        deadline = time.monotonic() + 20  # the attacker's declaration reaches the server
        while not forged:
            assert time.monotonic() < deadline, "the attacker sees no step request"
            same(list(r.step(actions(0, n))), list(l.step(actions(0, n))), "probe step")
            steps += 1
        for k in range(50):
            same(list(r.step(actions(k, n))), list(l.step(actions(k, n))), f"step {k} under attack")
        info = json.loads(raw_request(z, "clutch/victim/info", header(8))[32:])
        assert info["steps"] == steps, "one server step per client step"
        r.close()
    finally:
        queryable.undeclare()
        z.close()


def _wait_unix_socket(path: str, proc: subprocess.Popen) -> None:
    import socket
    deadline = time.monotonic() + 20
    while True:
        try:
            with socket.socket(socket.AF_UNIX) as sock:
                sock.connect(path)
            return
        except OSError:
            assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, f"nothing listens on {path}"
            time.sleep(0.05)


PROBE = """\
import os, socket, sys
path = sys.argv[1]
for what, act in (("connect", lambda s: s.connect(path)),
                  ("bind", lambda s: s.bind(os.path.join(os.path.dirname(path), "impostor.sock")))):
    with socket.socket(socket.AF_UNIX) as s:
        try:
            act(s)
            print(what, "allowed")
        except PermissionError:
            print(what, "denied")
"""


def test_the_default_deployment_admits_no_other_user_and_refuses_an_impostor(server_binary):
    import shutil
    import tempfile

    base = tempfile.mkdtemp(prefix="clutch-deploy-")
    os.chmod(base, 0o755)  # anyone may look in: the server's own directory is what guards
    private = os.path.join(base, "private")
    sock = os.path.join(private, "clutch.sock")
    ep = f"unixsock-stream/{sock}"
    proc = subprocess.Popen([server_binary, "--listen", ep, "--name", "victim", "--log", "warn"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_unix_socket(sock, proc)
        assert os.stat(private).st_mode & 0o777 == 0o700
        r = remote.RemoteVectorEnv([ep], 2, **OPTIONS)
        l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
        same(r.reset(seed=1), l.reset(seed=1))
        for k in range(5):
            same(list(r.step(actions(k, 2))), list(l.step(actions(k, 2))), f"step {k}")
        r.close()
        # Another user can neither connect (so neither sniff nor open sessions) nor bind a
        # socket beside the server's.
        if os.geteuid() == 0 and os.path.exists("/usr/bin/python3"):
            out = subprocess.run(["/usr/bin/python3", "-I", "-c", PROBE, sock], user=65534,
                                 group=65534, capture_output=True, text=True, timeout=60)
            assert out.stdout.split() == ["connect", "denied", "bind", "denied"], out
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    # The server is down. Its address in a directory another user made (mode 0777, owned by
    # someone else where the suite can chown): an impostor listens there, playing `victim`.
    open_dir = os.path.join(base, "open")
    os.mkdir(open_dir)
    os.chmod(open_dir, 0o777)
    if os.geteuid() == 0:
        os.chown(open_dir, 65534, 65534)
    fake_ep = f"unixsock-stream/{os.path.join(open_dir, 'clutch.sock')}"
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", json.dumps([fake_ep]))
    c.insert_json5("scouting/multicast/enabled", "false")
    z = zenoh.open(c)
    token = z.liveliness().declare_token("clutch/victim/alive")
    try:
        with pytest.raises(remote.UntrustedEndpointError, match="not private to this user") as e:
            remote.RemoteVectorEnv([fake_ep], 2, **OPTIONS)
        assert open_dir in str(e.value) and isinstance(e.value, ConnectionError)
        # Nothing there at all: the server is down, a named error too.
        with pytest.raises(remote.NoServerError):
            remote.RemoteVectorEnv([f"unixsock-stream/{os.path.join(base, 'none', 'clutch.sock')}"], 2)
    finally:
        token.undeclare()
        z.close()
        shutil.rmtree(base, ignore_errors=True)
