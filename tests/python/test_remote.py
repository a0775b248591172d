"""End-to-end tests of ``clutch_env.remote`` against real ``clutch-zenoh-server`` processes.

Every server listens on its own free port of 127.0.0.1 (TCP), is started here (the binary is
built with cargo if needed, or taken from ``$CLUTCH_ZENOH_SERVER``) and stopped at the end of
its test. Loops are bounded in count and time.
"""

from __future__ import annotations

import hashlib
import hmac
import itertools
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

zenoh = pytest.importorskip("zenoh")
gym = pytest.importorskip("gymnasium")
from gymnasium.vector import AutoresetMode  # noqa: E402

import clutch_env  # noqa: E402
from clutch_env import remote  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OPTIONS = dict(
    time_limit=0.05,
    randomization={"engine_torque": [40.0, 120.0], "friction_scale": [0.8, 1.2]},
    sensors={"position_noise": 2e-5, "speed_noise": 0.5, "delay": 1},
    threads=1,
)


# -- servers -----------------------------------------------------------------------------
@pytest.fixture(scope="session")
def server_binary() -> str:
    """The server binary: ``$CLUTCH_ZENOH_SERVER``, or the release build of the workspace's
    binaries and tests: a part of the build of ``make rust-test`` (same units, same features;
    checked with cargo's ``--unit-graph``), so a no-op after it. ``--bins`` alone resolves the
    dependencies' features without the dev-dependencies, which rebuilds Zenoh and every crate
    it shares with them: 10-20 minutes of CI on two cores."""
    if os.environ.get("CLUTCH_ZENOH_SERVER"):
        return os.environ["CLUTCH_ZENOH_SERVER"]
    cmd = ["cargo", "build", "--release", "--workspace", "--bins", "--tests"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=3600)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed:\n{done.stderr[-3000:]}")
    return str(ROOT / "target" / "release" / "clutch-zenoh-server")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A ``clutch-zenoh-server`` process on 127.0.0.1:``port``."""

    def __init__(self, binary: str, name: str, port: int | None = None, *extra: str):
        self.binary, self.name, self.extra = binary, name, extra
        self.port = port or free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.proc: subprocess.Popen | None = None
        self.start()

    def start(self) -> None:
        args = [self.binary, "--listen", self.endpoint, "--name", self.name, "--log", "warn", *self.extra]
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 20
        while True:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.2).close()
                return
            except OSError:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"server exited: {self.proc.stderr.read().decode()[-2000:]}")
                if time.monotonic() > deadline:
                    raise RuntimeError(f"server {self.name} not listening after 20 s")
                time.sleep(0.05)

    def kill(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def servers(server_binary):
    """A factory of servers, all stopped at the end of the test."""
    started: list[Server] = []

    def make(name: str, *extra: str, port: int | None = None) -> Server:
        s = Server(server_binary, name, port, *extra)
        started.append(s)
        return s

    yield make
    for s in started:
        s.stop()


def raw_session(endpoint: str):
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


#: Transmission counters of the raw requests of this process (strictly increasing, as each
#: session's must be).
COUNTERS = itertools.count(1)


def tag(token: bytes, domain: bytes, key: str, counter: int, payload: bytes) -> bytes:
    """HMAC-SHA256(token, domain || key || 0 || counter || payload) (PROTOCOL.md
    § Authentication)."""
    msg = domain + key.encode() + b"\0" + struct.pack("<Q", counter) + payload
    return hmac.new(token, msg, hashlib.sha256).digest()


def attachment(token: bytes, key: str, counter: int, payload: bytes) -> bytes:
    """A session request's attachment: the transmission counter, then the tag."""
    return struct.pack("<Q", counter) + tag(token, b"Q", key, counter, payload)


def raw_request(session, key: str, payload: bytes, timeout: float = 5.0, token: bytes | None = None) -> bytes:
    """``payload`` on ``key``; with ``token``, sent as a new transmission of a session
    request (PROTOCOL.md § Authentication) and the reply's tag checked."""
    counter = next(COUNTERS)
    att = None if token is None else attachment(token, key, counter, payload)
    reply = session.get(key, payload=payload, timeout=timeout, attachment=att).recv()
    sample = reply.ok if reply.ok is not None else reply.err
    out = sample.payload.to_bytes()
    # Replies to authenticated requests are tagged; the error of an unknown session is not.
    if token is not None and reply.ok is not None and (out[6] != 0xFF or error_code(out) != 6):
        want = tag(token, b"R", key, counter, out)
        assert hmac.compare_digest(reply.ok.attachment.to_bytes(), want), "reply tag"
    return out


def header(msg_type: int, request_id: int = 0, flags: int = 0, n: int = 0, d: int = 0,
           bin_len: int = 0, json_len: int = 0) -> bytes:
    return struct.pack("<4sHBBQIIII", b"CLZB", 3, msg_type, flags, request_id, n, d, bin_len, json_len)


def freeze(pid: int) -> None:
    """SIGSTOP, then waits until the kernel has stopped every thread of ``pid`` (a thread
    running on another core when the signal is sent could otherwise still answer)."""
    os.kill(pid, signal.SIGSTOP)
    deadline = time.monotonic() + 10
    while True:
        states = []
        for task in Path(f"/proc/{pid}/task").iterdir():
            try:
                states.append((task / "stat").read_text().rsplit(") ", 1)[1][:1])
            except (OSError, IndexError):
                pass
        if states and all(st in "Tt" for st in states):
            return
        assert time.monotonic() < deadline, f"{pid} does not stop"
        time.sleep(0.005)


def error_code(reply: bytes) -> int:
    assert reply[6] == 0xFF, f"not an error reply: type 0x{reply[6]:02x}"
    return json.loads(reply[32:])["code"]


def session_count(endpoint: str, name: str) -> int:
    s = raw_session(endpoint)
    try:
        return json.loads(raw_request(s, f"clutch/{name}/info", header(8))[32:])["sessions"]
    finally:
        s.close()


# -- comparison --------------------------------------------------------------------------
def same(a, b, path="") -> None:
    """Deep, bitwise equality of step outputs and infos (NaN equal to NaN)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{path}: keys {sorted(a)} vs {sorted(b)}"
        for k in a:
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), f"{path}: {a!r} vs {b!r}"
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{path}: {type(b)}"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{path}: {a.dtype}{a.shape} vs {b.dtype}{b.shape}"
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a, b)):
                same(x, y, f"{path}[{i}]")
        else:
            assert a.tobytes() == b.tobytes(), f"{path}: {a} vs {b}"
    elif isinstance(a, float) and isinstance(b, float):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def actions(k: int, n: int, salt: int = 0) -> np.ndarray:
    i = np.arange(n)
    x = ((k * 7919 + i * 104729 + salt * 15485863) % 1000) / 1000.0
    return (2.4 * x - 1.2).astype(np.float32).reshape(n, 1)


def run_pair(remote_env, local_env, steps: int, salt: int = 0, seed: int = 3) -> int:
    """Steps both with the same actions and asserts bit-identical outputs; episodes ended."""
    same(remote_env.reset(seed=seed), local_env.reset(seed=seed), "reset")
    ended = 0
    n = local_env.num_envs
    for k in range(steps):
        a = actions(k, n, salt)
        r, l = remote_env.step(a), local_env.step(a)
        same(list(r), list(l), f"step {k}")
        ended += int(np.sum(r[2] | r[3]))
    return ended


# -- tests -------------------------------------------------------------------------------
def test_the_public_names_of_the_former_module_remain():
    from clutch_env.remote import RemoteVecEnv, RemoteVectorEnv  # noqa: F401

    for name in ("PROTOCOL_VERSION", "ERROR_CODES", "OPEN", "RESET", "STEP", "SPEC", "SNAPSHOT",
                 "RESTORE", "CLOSE", "INFO", "ERROR", "RemoteError", "ServerError",
                 "InvalidRemoteArgumentError", "RemoteTimeoutError", "ServerLostError",
                 "NoServerError", "shard_sizes", *remote.__all__):
        assert hasattr(remote, name), name
    assert remote.shard_sizes(7, 3) == [3, 2, 2]
    assert issubclass(remote.InvalidRemoteArgumentError, (clutch_env.ClutchEnvError, ValueError))


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("action_mode", ["direct", "residual"])
def test_remote_equals_local_vector_env(servers, mode, action_mode):
    s = servers("ref")
    opts = dict(OPTIONS, action_mode=action_mode)
    r = remote.RemoteVectorEnv([s.endpoint], 5, autoreset_mode=mode, **opts)
    l = clutch_env.ClutchVectorEnv(5, autoreset_mode=mode, **opts)
    assert r.single_observation_space == l.single_observation_space
    assert r.single_action_space == l.single_action_space
    assert r.observation_space == l.observation_space and r.action_space == l.action_space
    assert r.metadata["autoreset_mode"] == mode
    assert r.config == l.config
    assert r.observation_names == l.observation_names
    assert run_pair(r, l, 130) > 0
    # A masked reset with per-env seeds.
    mask = np.array([True, False, True, False, True])
    same(r.reset(seed=[4, None, 6, 7, 8], options={"reset_mask": mask}),
         l.reset(seed=[4, None, 6, 7, 8], options={"reset_mask": mask}), "masked reset")
    for k in range(30):
        same(list(r.step(actions(k, 5))), list(l.step(actions(k, 5))), f"after masked reset {k}")
    r.close()
    assert session_count(s.endpoint, "ref") == 0


def test_coordinated_action_sharded_equals_local(servers):
    """Two action entries per env (clutch current, engine torque request) over two shards."""
    a, b = servers("coord-a"), servers("coord-b")
    opts = dict(OPTIONS, task="upshift", action_mode="coordinated")
    r = remote.RemoteVectorEnv([a.endpoint, b.endpoint], 5, **opts)
    l = clutch_env.ClutchVectorEnv(5, **opts)
    assert r.single_action_space == l.single_action_space and r.single_action_space.shape == (2,)
    same(r.reset(seed=3), l.reset(seed=3), "reset")
    ended = 0
    for k in range(90):
        act = actions(k, 10).reshape(5, 2)
        rs, ls = r.step(act), l.step(act)
        same(list(rs), list(ls), f"step {k}")
        ended += int(np.sum(rs[2] | rs[3]))
    assert ended > 0
    with pytest.raises(clutch_env.InvalidInputError, match="actions"):
        r.step(np.zeros(5, np.float32))
    r.close()


def test_seed_list_with_none_equals_local(servers):
    """One reset rule for both: ``None`` in a seed list keeps a seeded env's stream and draws
    from the env's generator before the first seeding."""
    a, b = servers("none-a"), servers("none-b")
    r = remote.RemoteVectorEnv([a.endpoint, b.endpoint], 5, **OPTIONS)  # sharded: offsets too
    l = clutch_env.ClutchVectorEnv(5, **OPTIONS)
    r.np_random, l.np_random = np.random.default_rng(3), np.random.default_rng(3)
    seeds = [4, None, 6, None, 8]
    same(r.reset(seed=seeds), l.reset(seed=seeds), "never seeded")
    for k in range(40):
        same(list(r.step(actions(k, 5))), list(l.step(actions(k, 5))), f"step {k}")
    same(r.reset(seed=seeds), l.reset(seed=seeds), "seeded")
    for k in range(40):
        same(list(r.step(actions(k, 5, 1))), list(l.step(actions(k, 5, 1))), f"after reseeding {k}")
    r.close()


def test_options_and_arguments_are_checked_as_locally(servers, tmp_path):
    s = servers("args")
    (tmp_path / "p.toml").write_text("[scenario]\nengine_torque = 80.0\n")
    r = remote.RemoteVectorEnv([s.endpoint], 2, params=tmp_path / "p.toml", randomization="nominal",
                               threads=1)
    l = clutch_env.ClutchVectorEnv(2, params=tmp_path / "p.toml", randomization="nominal", threads=1)
    assert r.config == l.config and r.config["params"]["scenario"]["engine_torque"] == 80.0
    same(r.reset(seed=2), l.reset(seed=2))
    # The client-side checks are the local fronts': same error classes and fields.
    for call in (
        lambda e: e.reset(options={"reset_mask": [True, False]}),
        lambda e: e.reset(options={"reset_mask": np.array([False, False])}),
        lambda e: e.reset(options={"difficulty": 1}),
        lambda e: e.reset(seed=[1, 2, 3]),
        lambda e: e.reset(seed=-1),
        lambda e: e.step(np.zeros((2, 3), np.float32)),
    ):
        with pytest.raises(clutch_env.ClutchEnvError) as local_error:
            call(l)
        with pytest.raises(type(local_error.value)) as remote_error:
            call(r)
        assert str(remote_error.value) == str(local_error.value)
    with pytest.raises(clutch_env.InvalidInputError, match="snapshot"):
        r.restore("{}")
    r.close()
    for kwargs, error in (
        ({"num_envs": 0}, clutch_env.InvalidInputError),
        ({"num_envs": 2.0}, clutch_env.InvalidTypeError),
        ({"autoreset": "same_step"}, clutch_env.InvalidInputError),
        ({"autoreset_mode": "sometimes"}, clutch_env.InvalidInputError),
        ({"randomization": "wild"}, clutch_env.ParseError),
        ({"params": tmp_path / "missing.toml"}, clutch_env.ClutchIOError),
    ):
        with pytest.raises(error):
            remote.RemoteVectorEnv([s.endpoint], **{"num_envs": 2, **kwargs})
    with pytest.raises(clutch_env.InvalidInputError, match="endpoints"):
        remote.RemoteVectorEnv([], 2)


def test_one_vector_env_sharded_over_two_servers(servers):
    a, b = servers("shard-a"), servers("shard-b")
    r = remote.RemoteVectorEnv([a.endpoint, b.endpoint], 7, autoreset_mode=AutoresetMode.SAME_STEP,
                               action_mode="residual", **OPTIONS)
    assert r.server_names == ["shard-a", "shard-b"]
    assert session_count(a.endpoint, "shard-a") == 1 and session_count(b.endpoint, "shard-b") == 1
    l = clutch_env.ClutchVectorEnv(7, autoreset_mode=AutoresetMode.SAME_STEP, action_mode="residual", **OPTIONS)
    assert run_pair(r, l, 120) >= 7
    # `servers=` picks and orders them.
    r2 = remote.RemoteVectorEnv([a.endpoint, b.endpoint], 3, servers=["shard-b"], **OPTIONS)
    assert r2.server_names == ["shard-b"]
    r2.close()
    r.close()


def test_two_clients_two_sessions_interleaved(servers):
    s = servers("shared")
    r1 = remote.RemoteVectorEnv([s.endpoint], 3, **OPTIONS)
    r2 = remote.RemoteVectorEnv([s.endpoint], 4, action_mode="residual", **OPTIONS)
    assert r1.session_ids != r2.session_ids
    l1 = clutch_env.ClutchVectorEnv(3, **OPTIONS)
    l2 = clutch_env.ClutchVectorEnv(4, action_mode="residual", **OPTIONS)
    same(r1.reset(seed=1), l1.reset(seed=1))
    same(r2.reset(seed=2), l2.reset(seed=2))
    for k in range(100):
        same(list(r1.step(actions(k, 3, 1))), list(l1.step(actions(k, 3, 1))), f"client 1 step {k}")
        same(list(r2.step(actions(k, 4, 2))), list(l2.step(actions(k, 4, 2))), f"client 2 step {k}")
    assert session_count(s.endpoint, "shared") == 2
    r1.close()
    r2.close()


def test_sb3_twin_equals_clutch_vec_env(servers):
    from clutch_env.sb3 import ClutchVecEnv

    s = servers("sb3")
    r = remote.RemoteVecEnv([s.endpoint], 4, seed=7, **OPTIONS)
    l = ClutchVecEnv(4, seed=7, **OPTIONS)
    assert r.observation_space == l.observation_space and r.action_space == l.action_space
    same(r.reset(), l.reset(), "reset")
    ended = 0
    for k in range(120):
        a = actions(k, 4)
        r.step_async(a)
        l.step_async(a)
        (ro, rr, rd, ri), (lo, lr, ld, li) = r.step_wait(), l.step_wait()
        same([ro, rr, rd], [lo, lr, ld], f"step {k}")
        for x, y in zip(ri, li):
            x.pop("episode", {}).pop("t", None)
            y.pop("episode", {}).pop("t", None)
        same(ri, li, f"infos {k}")
        ended += int(rd.sum())
    assert ended > 0
    assert r.get_attr("render_mode") == [None] * 4
    # The attribute methods and env_method are the local front's.
    r.set_attr("difficulty", 2, indices=[1])
    assert r.get_attr("difficulty", indices=[1]) == [2] and r.env_is_wrapped(object) == [False] * 4
    same(r.env_method("reset", seed=4, indices=[0, 3]), l.env_method("reset", seed=4, indices=[0, 3]))
    r.close()


def test_snapshot_restore_resumes_exactly(servers):
    s = servers("snap")
    r = remote.RemoteVectorEnv([s.endpoint], 3, action_mode="residual", **OPTIONS)
    r.reset(seed=5)
    for k in range(20):
        r.step(actions(k, 3))
    snap = r.snapshot()
    first = [r.step(actions(k, 3)) for k in range(20, 70)]
    r.restore(snap)
    again = [r.step(actions(k, 3)) for k in range(20, 70)]
    for k, (x, y) in enumerate(zip(first, again)):
        same(list(x), list(y), f"replay {k}")
    r.close()


def test_bad_inputs_raise_clear_errors_and_change_nothing(servers):
    s = servers("errors")
    with pytest.raises(remote.InvalidRemoteArgumentError, match="time_limit"):
        remote.RemoteVectorEnv([s.endpoint], 2, time_limit=-1.0)
    # Unknown names are caught by the option code of the local fronts, with their error.
    with pytest.raises(clutch_env.InvalidTypeError, match="no_such_option"):
        remote.RemoteVectorEnv([s.endpoint], 2, no_such_option=1)
    with pytest.raises(remote.ServerError, match="limit_exceeded"):
        remote.RemoteVectorEnv([s.endpoint], 5000)
    r = remote.RemoteVectorEnv([s.endpoint], 2, **OPTIONS)
    l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
    with pytest.raises(gym.error.ResetNeeded):
        r.step(actions(0, 2))
    same(r.reset(seed=1), l.reset(seed=1))
    with pytest.raises(ValueError, match="shape"):
        r.step(np.zeros((3, 1), np.float32))
    with pytest.raises(remote.InvalidRemoteArgumentError, match="actions"):
        r.step(np.array([[0.0], [np.nan]], np.float32))
    for k in range(20):  # nothing changed
        same(list(r.step(actions(k, 2))), list(l.step(actions(k, 2))), f"step {k}")
    r.close()
    with pytest.raises(remote.RemoteError, match="closed"):
        r.step(actions(0, 2))
    with pytest.raises(remote.NoServerError):
        remote.RemoteVectorEnv([f"tcp/127.0.0.1:{free_port()}"], 1)


def test_a_request_over_the_servers_limit_is_refused_before_sending(servers):
    """Zenoh drops a message over the server's transport limit without any reply: the client
    refuses it itself, with a named error, instead of timing out."""
    s = servers("small", "--max-request-bytes", "65536")
    r = remote.RemoteVectorEnv([s.endpoint], 2, timeout=30.0, **OPTIONS)
    l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
    same(r.reset(seed=1), l.reset(seed=1))
    # Refused by the client itself: an OversizedRequestError, not the RemoteTimeoutError of a
    # request that Zenoh dropped (the error's type tells them apart; no clock needed).
    with pytest.raises(remote.OversizedRequestError, match="65536") as e:
        r.restore(["x" * 70_000])
    assert isinstance(e.value, ValueError) and (e.value.code, e.value.name) == (3, "oversized")
    for k in range(5):  # nothing changed
        same(list(r.step(actions(k, 2))), list(l.step(actions(k, 2))), f"step {k}")
    r.close()


def test_plain_python_protocol_and_malformed_requests(servers):
    """The protocol from plain Python (struct + numpy), and error replies with codes."""
    s = servers("raw")
    z = raw_session(s.endpoint)
    try:
        body = json.dumps({"num_envs": 2, "seed": 1, "config": {"threads": 1}}).encode()
        reply = raw_request(z, "clutch/raw/open", header(1, 0, json_len=len(body)) + body)
        assert reply[6] == 0x81
        opened = json.loads(reply[32:])
        sid, token = opened["session"], bytes.fromhex(opened["token"])
        base = f"clutch/raw/{sid}"
        # Claimed by this client's liveliness token (else closed after --claim-timeout).
        alive = z.liveliness().declare_token(f"{base}/client")
        step = header(3, 1, n=2, bin_len=8) + np.zeros(2, "<f4").tobytes()
        assert error_code(raw_request(z, f"{base}/step", step, token=token)) == 7  # before any reset
        assert error_code(raw_request(z, f"{base}/step", step)) == 6  # no tag: as unknown
        reply = raw_request(z, f"{base}/reset", header(2, 1), token=token)
        assert reply[6] == 0x82
        n, d = struct.unpack_from("<II", reply, 16)
        obs = np.frombuffer(reply, "<f4", n * d, 32).reshape(n, d)
        assert obs.shape == (2, 6) and np.isfinite(obs).all()
        cases = {
            "truncated": (step[:20], 2),
            "bad magic": (b"XXXX" + step[4:], 1),
            "trailing": (step + b"\0", 1),
            "version": (step[:4] + b"\x07\x00" + step[6:], 5),
            "version 2": (step[:4] + b"\x02\x00" + step[6:], 5),
            "unknown type": (step[:6] + b"\x42" + step[7:], 4),
            "wrong count": (header(3, 2, n=3, bin_len=12) + bytes(12), 8),
            "out of order": (header(3, 0, n=2, bin_len=8) + bytes(8), 7),
            "last id, other content": (header(3, 1, n=2, bin_len=8) + bytes(8), 7),
        }
        for what, (payload, code) in cases.items():
            assert error_code(raw_request(z, f"{base}/step", payload, token=token)) == code, what
        assert error_code(raw_request(z, "clutch/raw/0000000000000000/step", step, token=token)) == 6
        reply = raw_request(z, f"{base}/step", header(3, 2, n=2, bin_len=8) + bytes(8), token=token)
        assert reply[6] == 0x83  # the session went on, untouched
        alive.undeclare()
    finally:
        z.close()


def test_killed_server_is_reported_and_a_restarted_one_serves(servers):
    s = servers("victim")
    r = remote.RemoteVectorEnv([s.endpoint], 2, timeout=3.0, **OPTIONS)
    r.reset(seed=1)
    for k in range(10):
        r.step(actions(k, 2))
    s.kill()
    t = time.monotonic()
    with pytest.raises((remote.ServerLostError, remote.NoServerError, remote.RemoteTimeoutError)) as e:
        r.step(actions(10, 2))
    # A hang guard, not a speed bound: the report comes from the server's loss or the 3 s
    # timeout, never from retries that multiply it (3x the timeout passes on a slow machine).
    assert time.monotonic() - t < 3 * 3.0, "reported within the timeout, not after retries"
    assert "victim" in str(e.value)
    # The liveliness token's removal arrives within the timeout: the server is reported lost.
    deadline = time.monotonic() + 3.0
    while not r._batch.shards[0].lost() and time.monotonic() < deadline:
        time.sleep(0.02)
    with pytest.raises(remote.ServerLostError, match="lost"):
        r.step(actions(11, 2))
    r.close()  # does not hang on a dead server
    s.start()  # same port
    r = remote.RemoteVectorEnv([s.endpoint], 2, timeout=3.0, **OPTIONS)
    r.reset(seed=1)
    r.step(actions(0, 2))
    r.close()


def test_timeout_gives_a_clear_error_and_the_same_step_can_be_retried(servers):
    s = servers("frozen")
    r = remote.RemoteVectorEnv([s.endpoint], 2, timeout=1.0, **OPTIONS)
    l = clutch_env.ClutchVectorEnv(2, **OPTIONS)
    same(r.reset(seed=1), l.reset(seed=1))
    freeze(s.proc.pid)
    try:
        t = time.monotonic()
        with pytest.raises(remote.RemoteTimeoutError, match="within 1.0 s"):
            r.step(actions(0, 2))
        # It waited for the timeout (the lower bound is the rule); the upper bound only guards
        # against a hang or repeated waits (10x the timeout: any machine speed passes).
        assert 0.9 <= time.monotonic() - t <= 10 * 1.0
    finally:
        os.kill(s.proc.pid, signal.SIGCONT)
    # The retried step carries the same request id: executed once, whichever copy arrived.
    same(list(r.step(actions(0, 2))), list(l.step(actions(0, 2))), "retried step")
    for k in range(1, 20):
        same(list(r.step(actions(k, 2))), list(l.step(actions(k, 2))), f"step {k}")
    r.close()


def test_authentication_and_access_control(servers, tmp_path):
    creds = tmp_path / "credentials.txt"
    creds.write_text("agent:agent-secret\nintruder:intruder-secret\n")
    port = free_port()
    config = tmp_path / "server.json5"
    config.write_text(textwrap.dedent(f"""\
        {{
          mode: "peer",
          listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
          scouting: {{ multicast: {{ enabled: false }} }},
          transport: {{ auth: {{ usrpwd: {{ dictionary_file: "{creds}" }} }} }},
          access_control: {{
            enabled: true,
            default_permission: "deny",
            rules: [{{ id: "clutch", permission: "allow", flows: ["ingress", "egress"],
                       messages: ["query", "reply", "liveliness_token", "liveliness_query",
                                  "declare_liveliness_subscriber"],
                       key_exprs: ["clutch/**"] }}],
            subjects: [{{ id: "agents", usernames: ["agent"] }}],
            policies: [{{ rules: ["clutch"], subjects: ["agents"] }}],
          }},
        }}"""))
    s = servers("guarded", "--config", str(config), port=port)

    def login(user=None, password=None):
        cfg = {} if user is None else {"transport/auth/usrpwd/user": user,
                                       "transport/auth/usrpwd/password": password}
        return remote.RemoteVectorEnv([s.endpoint], 2, timeout=2.0, zenoh_config=cfg, **OPTIONS)

    with pytest.raises(remote.NoServerError, match="cannot connect"):
        login()
    with pytest.raises(remote.NoServerError, match="cannot connect"):
        login("agent", "guess")
    with pytest.raises(remote.NoServerError, match="no clutch-zenoh-server"):
        login("intruder", "intruder-secret")  # authenticated, outside the policy
    r = login("agent", "agent-secret")
    r.reset(seed=1)
    r.step(actions(0, 2))
    r.close()


def test_sessions_closed_at_interpreter_exit(servers):
    s = servers("atexit")
    script = textwrap.dedent(f"""\
        import sys
        sys.path[:0] = {[p for p in sys.path if p]!r}
        from clutch_env import remote
        r = remote.RemoteVectorEnv([{s.endpoint!r}], 2, threads=1)
        r.reset(seed=1)
        r.step([[0.0], [0.0]])
        print("open", flush=True)
        """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "open" in out.stdout, out.stderr[-2000:]
    assert session_count(s.endpoint, "atexit") == 0


def test_the_protocol_documents_example_runs(servers):
    """PROTOCOL.md's example (a client without any library of the package) against a server."""
    s = servers("example")
    text = (ROOT / "zenoh-bridge" / "PROTOCOL.md").read_text()
    code = text.split("## Example (Python, no client library)", 1)[1].split("```python\n", 1)[1]
    code = code.split("```", 1)[0].replace("tcp/127.0.0.1:7447", s.endpoint)
    scope: dict = {}
    exec(compile(code, "PROTOCOL.md example", "exec"), scope)
    assert scope["obs"].shape == (4, 6) and np.isfinite(scope["rewards"]).all()
    assert session_count(s.endpoint, "example") == 0
    scope["z"].close()
