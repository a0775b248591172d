"""Speed of `clutch_env.fit` on a 1.4 s Fig. 6-style trace (BENCHMARKS.md).

The trace is generated from a plant with four parameters perturbed by up to 20 % (sensor noise
and quantisation on bearing position and chamber pressure), then fitted back from the defaults
with the default budget. Prints wall time, plant evaluations, env-steps per second inside the
fit and the error of each fitted value.

    python env-py/bench/bench_fit.py
"""

from __future__ import annotations

import argparse
import time

from clutch_env import fit as cfit

TRUE = {
    "solenoid.force_constant": 1.15,
    "actuator.bearing_damping": 0.85,
    "actuator.belleville_scale": 1.10,
    "fluid.kinematic_viscosity": 1.20,
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--generations", type=int, default=200, help="CMA-ES generations at most")
    args = p.parse_args()
    trace, truth = cfit.synthetic_trace(TRUE)
    n = len(trace.t)
    start = time.perf_counter()
    result = cfit.fit(trace, free=list(TRUE), generations=args.generations)
    wall = time.perf_counter() - start
    print(f"trace {trace.duration:.2f} s ({n} rows), {len(TRUE)} free parameters")
    print(f"wall {wall:.1f} s, {result.evaluations} plant evaluations, {result.env_steps:,} env-steps, "
          f"{result.env_steps / wall:,.0f} env-steps/s inside the fit")
    print("| parameter | true | fitted | error | relative std | identifiable |")
    print("|---|---:|---:|---:|---:|---|")
    for name in TRUE:
        err = result.fitted[name] / truth[name] - 1
        print(f"| `{name}` | {truth[name]:.6g} | {result.fitted[name]:.6g} | {err:+.2%} | "
              f"{result.rsd[name]:.2%} | {'yes' if result.identifiable[name] else 'no'} |")


if __name__ == "__main__":
    main()
