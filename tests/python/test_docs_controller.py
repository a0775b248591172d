"""docs/controller.md ("Test your controller") runs as written: its controller file, its
`evaluate` command and its Python snippet, in one empty directory; the printed tables score
the example controller and tuned slip control on the same plants, with the figures the page
shows."""

import csv
import os
import re
import shlex
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAGE = os.path.join(ROOT, "docs", "controller.md")


def _blocks(lang):
    text = open(PAGE, encoding="utf-8").read()
    return [m.group(1) for m in re.finditer(rf"^```{lang}\n(.*?)^```", text, re.S | re.M)]


def test_the_controller_page_runs_and_scores_it_beside_tuned_slip_control(tmp_path):
    files = [b for b in _blocks("python") if b.startswith("# ") and b.split("\n", 1)[0].endswith(".py")]
    snippets = [b for b in _blocks("python") if b not in files]
    commands = [line for b in _blocks("sh") for line in b.splitlines() if line.strip()]
    assert files and snippets and len(commands) == 1
    for block in files:
        (tmp_path / block.split("\n", 1)[0][2:].strip()).write_text(block)
    args = shlex.split(commands[0])
    assert args[:3] == ["python", "-m", "clutch_env"]
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, *args[1:]], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    families = len(args[args.index("--families") + 1:args.index("--out")])
    assert out.stdout.count("| metric | ramp (paper) | slip_control (tuned) | SlipRamp |") == 2 + families
    assert "| SlipRamp |" in out.stdout.split("ΔJ vs slip_control (tuned)")[1]
    with open(tmp_path / "results" / "mine" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    plants = {p: {(r["family"], r["scenario"]) for r in rows if r["policy"] == p} for p in ("slip_control (tuned)", "SlipRamp")}
    assert plants["SlipRamp"] == plants["slip_control (tuned)"] and len(plants["SlipRamp"]) == 31 + families * 30
    # The figures the page shows are the command's.
    page = open(PAGE, encoding="utf-8").read()
    randomised = out.stdout.split("### randomised plants")[1].split("###")[0]
    for label in ("J mean [95 % CI]", "normalised score", "peak jerk [m/s³]"):
        row = next(line for line in randomised.splitlines() if line.startswith(f"| {label} |"))
        assert row in page, f"docs/controller.md shows another {label} row than the command prints:\n{row}"
    after = out.stdout.split("ΔJ vs slip_control (tuned) [95 % CI] |")[1]
    paired = next(line for line in after.splitlines() if line.startswith("| SlipRamp | "))
    assert paired in page, paired
    # The Python snippet: the same scores through the API.
    for k, code in enumerate(snippets):
        script = tmp_path / f"snippet{k}.py"
        script.write_text(code)
        run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=900)
        assert run.returncode == 0, run.stderr[-3000:]
        assert "| metric | SlipRamp | slip_control (tuned) |" in run.stdout
        j = next(line for line in randomised.splitlines() if line.startswith("| J mean"))
        assert j.split(" | ")[3] in run.stdout  # SlipRamp's mean J [CI], as from the command line
