#!/usr/bin/env python3
"""Wall time of `hess simulate` vs `fmpy simulate` for the same FMU, input and step count,
measured in the same run (each run as a separate process, result CSV written, best of N).

    fmi_wall_bench.py FMU --hess PATH [--input-name i_b] [--steps 100000] [--repeat 3]

The input is a ramp on one Real input over the whole run, from +50 to -50 (the plant discharges
first and charges back, so no state of charge reaches a bound: a refused step would end both runs
early). Both result tables must have every row (steps + 1), else the script fails. Prints both
times and the ratio.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time


def best_time(cmd, repeat, env=None):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, env=env)
        elapsed = time.perf_counter() - t0
        if done.returncode != 0:
            sys.exit(f"{cmd[0]} failed: {done.stderr}")
        best = min(best, elapsed)
    return best


def main():
    p = argparse.ArgumentParser()
    p.add_argument("fmu")
    p.add_argument("--hess", required=True)
    p.add_argument("--input-name", default="i_b")
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--interval", type=float, default=0.01)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    stop = args.steps * args.interval
    fmpy_cli = [sys.executable, "-m", "fmpy.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "input.csv")
        with open(csv, "w") as f:
            f.write(f'"time","{args.input_name}"\n0.0,50.0\n{stop!r},-50.0\n')
        common = ["--stop-time", repr(stop), "--output-interval", repr(args.interval)]
        hess = best_time([args.hess, "simulate", args.fmu, "--input", csv, "--output",
                          os.path.join(tmp, "hess.csv")] + common, args.repeat)
        fmpy = best_time(fmpy_cli + ["simulate", args.fmu, "--input-file", csv, "--output-file",
                                     os.path.join(tmp, "fmpy.csv")] + common, args.repeat)
        for name in ("hess.csv", "fmpy.csv"):
            with open(os.path.join(tmp, name)) as f:
                rows = sum(1 for _ in f) - 1
            if rows != args.steps + 1:
                sys.exit(f"{name}: {rows} rows, expected {args.steps + 1}: the run ended early")
    print(f"{args.steps} steps of {os.path.basename(args.fmu)}: hess {hess:.3f} s, fmpy {fmpy:.3f} s, "
          f"fmpy/hess = {fmpy / hess:.1f}x (best of {args.repeat}, process wall time incl. CSV)")


if __name__ == "__main__":
    main()
