"""``python -m clutch_env {demo,train,search,evaluate,fit,tune,oracle,dataset}``."""

from __future__ import annotations

import argparse
import importlib
import sys

#: The sub-commands: name -> (module, help).
COMMANDS = {
    "demo": ("demo", "one engagement through gymnasium.make with the backstepping policy"),
    "train": ("train", "train an agent: SB3, sb3-contrib's RecurrentPPO or sbx-rl (needs the [train] extra)"),
    "evaluate": ("evaluate", "compare policies on the held-out set"),
    "fit": ("fit", "fit the plant's parameters to a measured trace (CMA-ES; needs the [fit] extra)"),
    "tune": ("tune", "tune a baseline's settings on a training plant set (CMA-ES; needs the [fit] extra)"),
    "search": ("search", "CMA-ES on a trained policy's deterministic cost (needs the [fit] and [train] extras)"),
    "oracle": ("oracle", "the achievable bound of a task's held-out plants (CMA-ES per plant; needs the [fit] extra)"),
    "dataset": ("dataset", "write engagements as a Minari dataset (offline RL; needs the [dataset] extra)"),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m clutch_env")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, text) in COMMANDS.items():
        mod = importlib.import_module(f"clutch_env.{module}")
        mod.add_arguments(sub.add_parser(name, help=text, formatter_class=argparse.ArgumentDefaultsHelpFormatter))
    args = parser.parse_args(argv)
    mod = importlib.import_module(f"clutch_env.{COMMANDS[args.command][0]}")
    mod.main(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
