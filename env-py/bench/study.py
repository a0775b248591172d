"""The learned-versus-classical study: train every (task, agent, seed) run, resumably.

Each run is ``python -m clutch_env train`` in its own directory
``<root>/<task>/<algo>_<mode>/seed<k>`` on the task's own randomisation (``randomization =
"task"``), one environment thread and one torch thread, a fixed step budget and a wall-clock cap.
Runs go ``--parallel`` at a time. A run whose ``model.zip`` holds ``--steps`` steps is
skipped, one with fewer (stopped by the cap) or with checkpoints is resumed, so the script can be stopped and started again at any moment. It
prints the evaluation command for the finished runs at the end (``python -m clutch_env
evaluate``, which groups the seeds of one agent into one row with intervals over seeds).

    python env-py/bench/study.py --tasks upshift launch --seeds 0 1 2 --steps 600000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import clutch_env

#: agent name -> (algorithm, action mode, residual over the *tuned* base controller).
AGENTS = {"ppo_residual": ("ppo", "residual", False), "ppo_direct": ("ppo", "direct", False),
          "sac_residual": ("sac", "residual", False), "sac_direct": ("sac", "direct", False),
          "ppo_residual_tuned": ("ppo", "residual", True), "sac_residual_tuned": ("sac", "residual", True),
          # Issue 33: residual over the tuned base on the fast path (sbx-rl, 256 envs), with an
          # observation history, and recurrent (sb3-contrib RecurrentPPO).
          "fast_mlp": ("ppo", "residual", True), "fast_history": ("ppo", "residual", True),
          "recurrent": ("recurrent_ppo", "residual", True),
          # ... and the asymmetric actor-critic: the critic also sees the drawn plant.
          "asym_mlp": ("ppo", "residual", True),
          # ... and the fast MLP whose mean starts exactly at the base (train.start_at_base).
          "fast_zero": ("ppo", "residual", True),
          # ... and the fast MLP on the running credit (the shuffle charged as its window fills).
          "fast_running": ("ppo", "residual", True),
          # ... and the fast MLP with γ = 0.995 (the launch's measured discount, BENCHMARKS.md).
          "fast_discounted": ("ppo", "residual", True),
          # ... and the fast MLP on the -v2 ids' action (5 mA per unit over ±10: ±50 mA).
          "fast_fine": ("ppo", "residual", True),
          # ... and the fast MLP exploring with noise held over 16 steps, on a falling rate.
          "fast_held": ("ppo", "residual", True),
          # ... and that agent with its noise falling to exp(-6) over the run.
          "fast_anneal": ("ppo", "residual", True)}
#: The issue-33 agents' own settings: backend, observation history and hyperparameter file
#: (``{task}`` is ``_launch`` for the launch, empty for the gearshifts).
OWN = {"fast_mlp": ("sbx", 0, "fast_ppo{task}.yml"), "fast_history": ("sbx", 16, "fast_ppo{task}.yml"),
       "recurrent": ("sb3", 0, "recurrent_quiet{task}.yml"), "asym_mlp": ("sb3", 0, "asym_ppo{task}.yml"),
       "fast_zero": ("sbx", 0, "fast_zero{task}.yml"), "fast_running": ("sbx", 0, "fast_ppo{task}.yml"),
       "fast_discounted": ("sbx", 0, "fast_discounted{task}.yml"),
       "fast_fine": ("sbx", 0, "fast_fine{task}.yml"), "fast_held": ("sbx", 0, "fast_held{task}.yml"),
       "fast_anneal": ("sbx", 0, "fast_anneal{task}.yml")}
#: Agents whose critic sees the drawn plant (``train --privileged``).
PRIVILEGED = {"asym_mlp"}
#: Environment options of an agent's training env beyond the task's (the cost J is the same).
ENV_OPTIONS = {"fast_running": {"credit": "running"},
               "fast_fine": {"residual_scale": clutch_env.V2_RESIDUAL_SCALE, "action_bound": clutch_env.V2_ACTION_BOUND}}
HYPERPARAMS = Path(__file__).parent / "hyperparams"


def run_dir(root: Path, task: str, agent: str, seed: int) -> Path:
    return root / task / agent / f"seed{seed}"


def command(args: argparse.Namespace, task: str, agent: str, seed: int) -> list[str] | None:
    """The train command of one run, or None when it has finished."""
    out = run_dir(args.root, task, agent, seed)
    if (out / "model.zip").exists():
        # Finished, unless the wall-clock cap stopped it short of a larger --steps: continue.
        done = json.loads((out / "run.json").read_text()).get("total_timesteps", 0)
        if done >= args.steps:
            return None
    algo, mode, over_tuned = AGENTS[agent]
    options = {"task": task, "randomization": "task", "threads": 1, **ENV_OPTIONS.get(agent, {})}
    if over_tuned:
        # The residual action corrects the base controller with its shipped tuned settings.
        from clutch_env.tune import over_tuned as tuned_base

        options.update(tuned_base(task, args.base))
    cmd = [sys.executable, "-m", "clutch_env", "train", "--algo", algo, "--mode", mode,
           "--seed", str(seed), "--total-steps", str(args.steps),
           "--max-minutes", str(args.max_minutes), "--torch-threads", "1",
           "--env-options", json.dumps(options),
           "--out", str(out), "--no-progress-bar"]
    if agent in OWN:
        backend, history, file = OWN[agent]
        cmd += ["--backend", backend, "--history", str(history),
                "--hyperparams", str(HYPERPARAMS / file.format(task="_launch" if task == "launch" else ""))]
        if agent in PRIVILEGED:
            cmd.append("--privileged")
    elif args.hyperparams is not None:
        cmd += ["--hyperparams", str(args.hyperparams)]
    if args.validate_every:
        cmd += ["--validate-every", str(args.validate_every)]
        if args.validation_plants is not None:
            cmd += ["--validation-plants", str(args.validation_plants)]
    if (out / "model.zip").exists() or any(out.glob("checkpoints/*.zip")):
        cmd.append("--resume")
    return cmd


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["upshift", "downshift", "launch"])
    p.add_argument("--agents", nargs="+", default=["ppo_residual"], choices=sorted(AGENTS))
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=600_000, help="environment steps per run")
    p.add_argument("--max-minutes", type=float, default=8.0, help="wall-clock cap per run")
    p.add_argument("--parallel", type=int, default=2)
    p.add_argument("--base", default="backstepping",
                   help="base controller of the *_tuned agents (its shipped tuned settings)")
    p.add_argument("--hyperparams", type=Path, default=None,
                   help="YAML file of every run (default: the shipped clutch_env/hyperparams)")
    p.add_argument("--root", type=Path, default=Path("runs/study"))
    p.add_argument("--validate-every", type=int, default=0,
                   help="each run's validation curve: the deterministic policy scored every N steps")
    p.add_argument("--validation-plants", type=int, default=None,
                   help="randomised plants of the validation draw (None: train's own)")
    args = p.parse_args()
    if not 1 <= args.parallel <= 8:
        raise SystemExit(f"--parallel: {args.parallel} must be within 1..8")

    queue = [(t, a, s) for t in args.tasks for a in args.agents for s in args.seeds]
    running: list[tuple[subprocess.Popen, tuple[str, str, int], float]] = []
    while queue or running:
        while queue and len(running) < args.parallel:
            job = queue.pop(0)
            cmd = command(args, *job)
            if cmd is None:
                print(f"done already: {job}", flush=True)
                continue
            out = run_dir(args.root, *job)
            out.mkdir(parents=True, exist_ok=True)
            log = open(out / "train.log", "a")
            print(f"start {job}: {' '.join(cmd)}", flush=True)
            running.append((subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT),
                            job, time.monotonic()))
        time.sleep(2.0)
        for proc, job, t0 in list(running):
            if proc.poll() is not None:
                running.remove((proc, job, t0))
                print(f"end {job}: exit {proc.returncode} after "
                      f"{(time.monotonic() - t0) / 60:.1f} min", flush=True)

    for task in args.tasks:
        dirs = [str(run_dir(args.root, task, a, s)) for a in args.agents for s in args.seeds
                if (run_dir(args.root, task, a, s) / "model.zip").exists()]
        print(f"{task}: python -m clutch_env evaluate --task {task} "
              f"backstepping slip_control ramp pi {' '.join(dirs)}")


if __name__ == "__main__":
    main()
