"""The study's policy searches: CMA-ES on the deterministic cost of each selected run.

For every task and seed, ``python -m clutch_env search`` starts from the study's selected run
``<runs>/<task>/<source>-s<k>`` (``select_best.py``'s output) and writes
``<runs>/<task>/<agent>-s<k>``, ``--parallel`` at a time, each on one core. A search whose
``run.json`` records at least ``--generations`` is skipped; an interrupted one resumes from its
saved state, so the script can be stopped and started again at any moment. It prints the
evaluation command at the end.

    .venv/bin/python env-py/bench/search_study.py --tasks launch downshift --seeds 0 1 2
    .venv/bin/python env-py/bench/search_study.py --tasks upshift --seeds 0 1 2 --agent search_wide --plants 64 --sigma0 0.01 --validation-plants 200
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

# Paths below the working directory as relative ones: the command each run records does not
# name this machine's directories.
from clutch_env.search import shown

ROOT = Path(__file__).resolve().parents[2]


def command(args: argparse.Namespace, task: str, seed: int) -> list[str] | None:
    """The search command of one (task, seed), or None when it has finished."""
    out = args.runs / task / f"{args.agent}-s{seed}"
    record = out / "run.json"
    if record.exists() and json.loads(record.read_text()).get("search", {}).get("generations", 0) >= args.generations:
        return None
    return [sys.executable, "-m", "clutch_env", "search", "--run", shown(args.runs / task / f"{args.source}-s{seed}"),
            "--out", shown(out), "--generations", str(args.generations), "--seed", str(seed),
            "--popsize", str(args.popsize), "--plants", str(args.plants), "--sigma0", str(args.sigma0),
            "--layers", args.layers, "--validation-plants", str(args.validation_plants)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=ROOT / "env-py/results/study33/runs")
    p.add_argument("--tasks", nargs="+", default=["upshift", "downshift", "launch"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--source", default="fast_held", help="the selected runs searched from: <source>-s<k>")
    p.add_argument("--agent", default="search_held", help="the searched runs' name: <agent>-s<k>")
    p.add_argument("--generations", type=int, default=120)
    p.add_argument("--popsize", type=int, default=16)
    p.add_argument("--plants", type=int, default=32)
    p.add_argument("--sigma0", type=float, default=0.02)
    p.add_argument("--layers", default="head")
    p.add_argument("--validation-plants", type=int, default=64)
    p.add_argument("--parallel", type=int, default=2)
    p.add_argument("--logs", type=Path, default=ROOT / "runs/search/logs")
    args = p.parse_args()
    args.logs.mkdir(parents=True, exist_ok=True)
    todo = [(t, s, c) for t in args.tasks for s in args.seeds if (c := command(args, t, s)) is not None]
    started: list[subprocess.Popen] = []
    running: list[subprocess.Popen] = []
    for task, seed, cmd in todo:
        while len(running) >= args.parallel:
            running = [r for r in running if r.poll() is None]
            time.sleep(5)  # polling the children, not a timing assumption
        print(" ".join(cmd), flush=True)
        log = open(args.logs / f"{task}-{args.agent}-s{seed}.log", "a")
        running.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
        started.append(running[-1])
    failed = sum(r.wait() != 0 for r in started)
    for task in args.tasks:
        print(f"python -m clutch_env evaluate --task {task} --limit 30 slip_control:tuned "
              f"{args.runs / task}/{args.source}-s* {args.runs / task}/{args.agent}-s*")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
