"""Every shell command and Python snippet of README.md and env-py/README.md runs (issue #14).

The snippets are extracted from the fenced ``sh`` and ``python`` blocks, so the READMEs cannot
drift from the code. Long commands run with a reduced budget (:data:`BUDGET`: fewer steps,
fewer plants, outputs in a temporary directory); commands that this suite itself is part of
(``make test``, ``pytest``), that install the package the suite runs on, or whose result is a
test of ``make test`` already (the Rust verification tests) are checked for their form only
(:data:`COVERED`). Remote snippets need a ``clutch-zenoh-server`` and run in test_remote.py.
"""

import os
import re
import shlex
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
READMES = ("README.md", "env-py/README.md")

#: Commands not run here, by prefix, with where they are run or checked instead.
COVERED = {
    "make test": "this suite is part of it (tests/python/test_make.py checks its order)",
    "make demo": "tests/python/test_make.py checks its steps; CI runs the demo's parts",
    "pip install": "the suite runs on the package `make install` installed",
    "maturin develop": "an alternative to `pip install ./env-py`",
    "python -m pytest": "this suite",
    "cargo test": "`make test` runs every Rust test",
    "cargo bench": "a benchmark (BENCHMARKS.md)",
}

#: Reduced budgets: (pattern, replacement) applied to a command or snippet before it runs.
BUDGET = (
    (r"--max-minutes \S+", "--max-minutes 0.2"),
    (r"--total-steps \S+", ""),
    (r"(-m clutch_env train)", r"\1 --total-steps 256 --n-envs 2 --no-progress-bar"),
    (r"(-m clutch_env evaluate)", r"\1 --limit 1"),
    (r"--n (\d+)", "--n 3"),
    (r"\.learn\([\d_]+\)", ".learn(256)"),
    (r"n_eval_episodes=\d+", "n_eval_episodes=2"),
    (r" &$", ""),
    (r"(bench_vector\.py)", r"\1 --sizes 1 --repeats 1 --scale 0.01"),
    (r"(-m clutch_env fit .*)$", r"\1 --generations 2"),
    (r"(bench_fit\.py)", r"\1 --generations 2"),
)


def _blocks(lang: str) -> list[tuple[str, int, str]]:
    out = []
    for readme in READMES:
        text = open(os.path.join(ROOT, readme)).read()
        for m in re.finditer(rf"^```{lang}\n(.*?)^```", text, re.S | re.M):
            out.append((readme, text[: m.start()].count("\n") + 1, m.group(1)))
    return out


def _commands() -> list[tuple[str, int, str]]:
    cmds = []
    for readme, line, block in _blocks("sh"):
        for k, raw in enumerate(block.splitlines()):
            cmd = raw.split(" #")[0].strip()
            if cmd:
                cmds.append((readme, line + 1 + k, cmd))
    return cmds


def _reduced(text: str) -> str:
    for pattern, repl in BUDGET:
        text = re.sub(pattern, repl, text, flags=re.M)
    return text


def _env(tmp_path) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    return env


COMMANDS = _commands()


@pytest.mark.parametrize("readme, line, cmd", COMMANDS, ids=[f"{r}:{n}" for r, n, _ in COMMANDS])
def test_shell_command(readme, line, cmd, tmp_path):
    for prefix, why in COVERED.items():
        if cmd.removeprefix(".venv/bin/").removeprefix("python -m ").startswith(prefix) or cmd.startswith(prefix) \
                or f" {prefix}" in f" {cmd}" and prefix.startswith("python -m pytest"):
            assert shlex.split(cmd)
            pytest.skip(f"not run here: {why}")
    cmd = _reduced(cmd)
    # Paths of the repository, outputs in the temporary directory.
    cmd = cmd.replace(".venv/bin/python", sys.executable)
    args = shlex.split(cmd)
    if args[:3] == ["cargo", "run", "--release"]:
        # Run as written: every build of the workspace has one feature set (workspace-hack/),
        # so `cargo run` reuses the build of `make test` instead of rebuilding env-core.
        rest = args[args.index("--") + 1:] if "--" in args else []
        if args[args.index("--bin") + 1] == "clutch-zenoh-server" and "--help" not in rest:
            pytest.skip("a server runs until stopped (tests/python/test_remote.py runs it)")
    for flag in ("--out", "--params", "--profile"):
        if flag in args:
            k = args.index(flag) + 1
            if flag == "--out" or not os.path.exists(os.path.join(ROOT, args[k])) and args[k].endswith((".csv", ".toml")) and args[k] != "fig6":
                if flag == "--out":
                    args[k] = str(tmp_path / os.path.basename(args[k]))
    if any(a in ("my.csv", "my.toml") for a in args):
        (tmp_path / "my.csv").write_text("t,i_c\n0,1.5\n0.5,0.2\n")
        (tmp_path / "my.toml").write_text("")
        args = [str(tmp_path / a) if a in ("my.csv", "my.toml") else a for a in args]
    if "--data" in args:  # a measured trace: the Fig. 6 open loop of the installed package
        import numpy as np

        import clutch_env

        k = args.index("--data") + 1
        trace = tmp_path / os.path.basename(args[k])
        run = clutch_env.simulate("fig6")
        cols = ["t", "i_c", "x_c1", "p_2"]
        np.savetxt(trace, np.column_stack([run[c] for c in cols]), delimiter=",",
                   header=",".join(cols), comments="")
        args[k] = str(trace)
    for flag in ("--report",):
        if flag in args:
            k = args.index(flag) + 1
            args[k] = str(tmp_path / args[k])
    if "evaluate" in args:  # evaluated runs: those the train commands of this README wrote
        args = [a for a in args if not a.startswith("runs/") or os.path.exists(os.path.join(tmp_path, a))]
    out = subprocess.run(args, cwd=ROOT, env=_env(tmp_path), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, f"{readme}:{line}: `{cmd}` failed:\n{out.stderr[-3000:]}"
    if args[:2] == ["cargo", "run"]:
        # After `make test`'s build (or `pip install ./env-py`'s), env-core is never rebuilt.
        assert "Compiling env-core" not in out.stderr, (
            f"{readme}:{line}: `{cmd}` rebuilt env-core: a dependency's features differ from "
            f"the other builds' (add them to workspace-hack/Cargo.toml), or the build is stale")


PYTHON = [b for b in _blocks("python")]


@pytest.mark.parametrize("readme, line, code", PYTHON, ids=[f"{r}:{n}" for r, n, _ in PYTHON])
def test_python_snippet(readme, line, code, tmp_path):
    if "clutch_env.remote" in code or "RemoteVectorEnv(" in code:
        pytest.skip("needs a clutch-zenoh-server: tests/python/test_remote.py runs the remote fronts")
    script = tmp_path / "snippet.py"
    script.write_text(_reduced(code))
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(tmp_path),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, f"{readme}:{line}: snippet failed:\n{out.stderr[-3000:]}"
