"""``python -m clutch_env {train,evaluate}``."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    from . import evaluate, train

    parser = argparse.ArgumentParser(prog="python -m clutch_env")
    sub = parser.add_subparsers(dest="command", required=True)
    train.add_arguments(sub.add_parser("train", help="train a stable-baselines3 agent"))
    evaluate.add_arguments(sub.add_parser("evaluate", help="compare policies on the held-out set"))
    args = parser.parse_args(argv)
    if args.command == "train":
        run = train.train(args)
        print(f"trained {run['algo']} ({run['mode']}) for {run['total_timesteps']} steps in {run['wall_time_s']} s -> {args.out}")
    else:
        evaluate.main(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
