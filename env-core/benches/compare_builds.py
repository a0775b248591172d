#!/usr/bin/env python3
"""Criterion's `step` bench of two builds side by side, interleaved, for a noisy machine.

Usage: env-core/benches/compare_builds.py OLD_BENCH_EXE NEW_BENCH_EXE [--rounds 3] [--sizes 64 1024 4096]

Each round runs every case (each size on 1 and 2 threads) in the old build, then in the new
one (`--measurement-time 4 --warm-up-time 1`); the table gives, per case, the median over the
rounds of criterion's median throughput, in thousands of env-steps/s, their ratio, and the
median of the rounds' own ratios (old and new measured back to back: the paired figure, less
exposed to a machine whose speed drifts between rounds).
Build the executables with `cargo bench -p env-core --bench step --no-run` in each checkout.
"""
import argparse
import re
import statistics
import subprocess

THRPT = re.compile(r"thrpt:\s+\[\S+ \S+ (\S+) (\S+)")


def run(exe: str, n: int, threads: int) -> float:
    out = subprocess.run(
        [exe, "--bench", f"batch/threads{threads}/{n}$", "--measurement-time", "4",
         "--warm-up-time", "1", "--noplot"],
        capture_output=True, text=True, check=True,
    ).stdout
    value, unit = THRPT.search(out).groups()
    return float(value) * {"Kelem/s": 1.0, "Melem/s": 1e3, "elem/s": 1e-3}[unit]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 1024, 4096])
    args = ap.parse_args()
    cases = [(n, t) for n in args.sizes for t in (1, 2)]
    results = {case: {"old": [], "new": []} for case in cases}
    for r in range(args.rounds):
        for case in cases:
            for build in ("old", "new"):
                results[case][build].append(run(getattr(args, build), *case))
            print(f"round {r + 1} N={case[0]} threads={case[1]}: "
                  f"old {results[case]['old'][-1]:.1f}k new {results[case]['new'][-1]:.1f}k",
                  flush=True)
    print("\n| N | threads | old | new | new / old | paired |\n|---:|---:|---:|---:|---:|---:|")
    for (n, t), res in results.items():
        old, new = statistics.median(res["old"]), statistics.median(res["new"])
        paired = statistics.median(b / a for a, b in zip(res["old"], res["new"]))
        print(f"| {n} | {t} | {old:.1f} | {new:.1f} | {new / old:.2f} | {paired:.2f} |")


if __name__ == "__main__":
    main()
