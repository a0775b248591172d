"""Every shell command and Python snippet of the README, the package README and the guide pages
runs as written (issues #14, #34).

The snippets are extracted from the fenced ``sh`` and ``python`` blocks of :data:`DOCS`, so the
pages cannot drift from the code; ``text`` blocks (the study's hour-long commands in
docs/results.md) are not run. The commands run in the order the pages give them, in one
scratch directory (so that an ``evaluate`` scores the run its page's ``train`` wrote: run alone,
it runs that ``train`` first), with the commands' own budgets: the pages show small ones.
Paths of the repository (``.venv/bin/python``, ``env-py/bench/...``) are the checkout's;
``cargo`` runs from the checkout with its ``--out`` in the scratch directory. Commands that
this suite itself is part of (``make test``, ``pytest``), that install the package the suite
runs on, that serve until stopped, or whose result is a test of ``make test`` already (the
Rust verification tests, ``make demo``'s test_make.py) are checked for their form only
(:data:`COVERED`). docs/controller.md has its own test (test_docs_controller.py), the
tutorial, the ecosystem and the fitting pages theirs (test_tutorial.py, test_ecosystem.py,
test_fit.py).
"""

import os
import re
import shlex
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOCS = ("README.md", "env-py/README.md", "docs/guide.md", "docs/results.md", "docs/learning.md")

#: Commands not run here, by prefix, with where they are run or checked instead.
COVERED = {
    "make test": "this suite is part of it (tests/python/test_make.py checks its order)",
    "make demo": "tests/python/test_make.py checks its steps and runs the demo",
    "pip install": "the suite runs on the package `make install` installed",
    "maturin develop": "an alternative to `pip install ./env-py`",
    "python -m pytest": "this suite",
    "cargo test": "`make test` runs every Rust test",
    "cargo bench": "a benchmark (BENCHMARKS.md)",
}


def _blocks(lang: str) -> list[tuple[str, int, str]]:
    out = []
    for doc in DOCS:
        text = open(os.path.join(ROOT, doc), encoding="utf-8").read()
        for m in re.finditer(rf"^```{lang}\n(.*?)^```", text, re.S | re.M):
            out.append((doc, text[: m.start()].count("\n") + 1, m.group(1)))
    return out


def _commands() -> list[tuple[str, int, str]]:
    cmds = []
    for doc, line, block in _blocks("sh"):
        for k, raw in enumerate(block.splitlines()):
            cmd = raw.split(" #")[0].strip()
            if cmd:
                cmds.append((doc, line + 1 + k, cmd))
    return cmds


COMMANDS = _commands()
PYTHON = _blocks("python")


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """The scratch directory every command of this module runs in (outputs, runs, traces)."""
    return tmp_path_factory.mktemp("work")


def _env() -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    return env


def _covered(cmd: str) -> str | None:
    bare = cmd.removeprefix(".venv/bin/").removeprefix("python -m ")
    for prefix, why in COVERED.items():
        if bare.startswith(prefix) or cmd.startswith(prefix) or (prefix == "python -m pytest" and " -m pytest" in cmd):
            return why
    return None


def _args(cmd: str, work) -> tuple[list[str], str]:
    """The command's arguments with the checkout's paths, and the directory it runs in."""
    args = shlex.split(cmd)
    args = [sys.executable if a in (".venv/bin/python", "python", "python3") and k == 0 else a for k, a in enumerate(args)]
    if args[0] == "cargo":
        # Run as written from the checkout (one feature set: workspace-hack/), outputs in `work`.
        for flag in ("--out",):
            if flag in args:
                k = args.index(flag) + 1
                args[k] = str(work / args[k])
        for k, a in enumerate(args):
            if a in ("my.csv", "my.toml", "trace.csv"):
                args[k] = str(work / a)
        return args, ROOT
    args = [os.path.join(ROOT, a) if "/" in a and not a.startswith(("runs/", "results/")) and
            os.path.exists(os.path.join(ROOT, a)) else a for a in args]
    return args, str(work)


def _inputs(args: list[str], work) -> None:
    """The inputs a page's command reads: a profile and parameter file, a measured trace."""
    if "my.csv" in " ".join(args) and not (work / "my.csv").exists():
        (work / "my.csv").write_text("t,i_c\n0,1.5\n0.5,0.2\n")
        (work / "my.toml").write_text("")
    if "--data" in args:  # a measured trace: the Fig. 6 open loop of the installed package
        import clutch_env

        trace = work / os.path.basename(args[args.index("--data") + 1])
        if not trace.exists():
            run = clutch_env.simulate("fig6")
            cols = ["t", "i_c", "x_c1", "p_2"]
            np.savetxt(trace, np.column_stack([run[c] for c in cols]), delimiter=",", header=",".join(cols),
                       comments="")


def _run(doc, line, cmd, work):
    args, cwd = _args(cmd, work)
    _inputs(args, work)
    # The runs it reads (an evaluate's policies, a search's --run): those its page's train writes.
    read = args if "evaluate" in args else args[args.index("--run") + 1:][:1] if "search" in args else []
    if read:
        for a in read:
            if a.startswith("runs/") and not (work / a).exists():
                producer = next((c for d, _, c in COMMANDS if " train " in f" {c} " and f"--out {a}" in c), None)
                assert producer, f"{doc}:{line}: no command of the docs writes {a}"
                _run(doc, line, producer, work)
    out = subprocess.run(args, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, f"{doc}:{line}: `{cmd}` failed:\n{out.stderr[-3000:]}"
    return out


@pytest.mark.parametrize("doc, line, cmd", COMMANDS, ids=[f"{d}:{n}" for d, n, _ in COMMANDS])
def test_shell_command(doc, line, cmd, work):
    why = _covered(cmd)
    if why is not None:
        assert shlex.split(cmd)
        pytest.skip(f"not run here: {why}")
    args = shlex.split(cmd)
    if args[:3] == ["cargo", "run", "--release"]:
        rest = args[args.index("--") + 1:] if "--" in args else []
        if args[args.index("--bin") + 1] == "clutch-zenoh-server" and "--help" not in rest:
            pytest.skip("a server runs until stopped (tests/python/test_remote.py runs it)")
    out = _run(doc, line, cmd, work)
    if args[:2] == ["cargo", "run"]:
        # After `make test`'s build (or `pip install ./env-py`'s), env-core is never rebuilt.
        assert "Compiling env-core" not in out.stderr, (
            f"{doc}:{line}: `{cmd}` rebuilt env-core: a dependency's features differ from "
            f"the other builds' (add them to workspace-hack/Cargo.toml), or the build is stale")


@pytest.mark.parametrize("doc, line, code", PYTHON, ids=[f"{d}:{n}" for d, n, _ in PYTHON])
def test_python_snippet(doc, line, code, work):
    if "clutch_env.remote" in code or "RemoteVectorEnv(" in code:
        pytest.skip("needs a clutch-zenoh-server: tests/python/test_remote.py runs the remote fronts")
    script = work / f"snippet_{os.path.basename(doc)}_{line}.py"
    script.write_text(code)
    out = subprocess.run([sys.executable, str(script)], cwd=work, env=_env(), capture_output=True, text=True,
                         timeout=900)
    assert out.returncode == 0, f"{doc}:{line}: snippet failed:\n{out.stderr[-3000:]}"


def test_the_readme_is_a_guide():
    """≤ 200 lines, the two commands with make demo's time, a quick start of ≤ 15 lines, no dated narrative."""
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    assert len(text.splitlines()) <= 200
    assert "make demo" in text and "make test" in text and "DEMO_TIME" not in text
    quick = text.split("## Quick start")[1].split("\n## ")[0]
    code = [line for block in re.findall(r"```(?:python|sh)\n(.*?)```", quick, re.S) for line in block.splitlines()]
    assert 0 < len(code) <= 15
    assert not re.search(r"20\d\d-\d\d-\d\d", text), "dates belong to docs/results.md and BENCHMARKS.md"
    for word in ("re-evaluated", "earlier", "was measured"):
        assert word not in text, word
