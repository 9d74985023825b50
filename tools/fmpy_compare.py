#!/usr/bin/env python3
"""Simulate an FMU with fmpy.simulate_fmu and with `hess simulate`, and compare the tables.

    fmpy_compare.py FMU --hess PATH [--input CSV] [--output-interval H] [--start-time T0]
                    [--stop-time T1] [--start NAME=VALUE ...] [--rtol 1e-12] [--atol 1e-300]
                    [--keep DIR]

Pass criteria: same column names in the same order, same number of rows, the *same* time
column (bit for bit: both sides compute t0 + k*h the same way and print it round-trip
exactly), and every value within |a - b| <= rtol * max(|a|, |b|) + atol. The default
rtol = 1e-12 is the project's requirement; the absolute floor atol = 1e-300 only lets two
values that are both (sub)normal-tiny around zero pass, it never hides a real difference.
Both sides print floats round-trip exactly (Python repr), so the comparison sees the numbers.
Exit status 0 on agreement, 1 with a report of the first differences otherwise.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

try:
    import fmpy
    from fmpy.util import read_csv, write_csv  # read_csv for the *input* table only
except ImportError as e:  # never skip: tell the user how to fix it
    sys.exit(f"fmpy is not importable ({e}): run tools/setup.sh")


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("fmu")
    p.add_argument("--hess", required=True, help="path to the hess binary")
    p.add_argument("--input")
    p.add_argument("--output-interval", type=float)
    p.add_argument("--start-time", type=float)
    p.add_argument("--stop-time", type=float)
    p.add_argument("--start", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--rtol", type=float, default=1e-12)
    p.add_argument("--atol", type=float, default=1e-300)
    p.add_argument("--keep", help="write both result tables into this folder")
    return p.parse_args()


def run_fmpy(args, out_csv):
    start_values = dict(pair.split("=", 1) for pair in args.start)
    result = fmpy.simulate_fmu(
        args.fmu,
        start_time=args.start_time,
        stop_time=args.stop_time,
        output_interval=args.output_interval,
        start_values=start_values,
        input=read_csv(args.input) if args.input else None,
    )
    write_csv(out_csv, result)


def run_hess(args, out_csv):
    cmd = [args.hess, "simulate", args.fmu, "--output", out_csv]
    if args.input:
        cmd += ["--input", args.input]
    for flag, value in [("--output-interval", args.output_interval), ("--start-time", args.start_time),
                        ("--stop-time", args.stop_time)]:
        if value is not None:
            cmd += [flag, repr(value)]
    for pair in args.start:
        cmd += ["--start", pair]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"hess simulate failed ({done.returncode}):\n{done.stderr}")


def load_table(path):
    """Read a result CSV as written by fmpy.util.write_csv (fmpy's read_csv cannot read its
    own Boolean cells, 'True'/'False'). Returns (names, columns as lists of floats)."""
    with open(path) as f:
        lines = f.read().splitlines()
    names = tuple(n.strip('"') for n in lines[0].split(","))
    columns = [[] for _ in names]
    for line in lines[1:]:
        for column, cell in zip(columns, line.split(",")):
            column.append({"True": 1.0, "False": 0.0}.get(cell, None) if cell in ("True", "False") else float(cell))
    return names, columns


def compare(fmpy_csv, hess_csv, rtol, atol):
    (names_a, a), (names_b, b) = load_table(fmpy_csv), load_table(hess_csv)
    problems = []
    if names_a != names_b:
        return [f"columns differ: fmpy {names_a} vs hess {names_b}"], 0, 0
    if len(a[0]) != len(b[0]):
        problems.append(f"row count differs: fmpy {len(a[0])} vs hess {len(b[0])}")
    n = min(len(a[0]), len(b[0]))
    worst, exact = 0.0, 0
    for j, name in enumerate(names_a):
        for i in range(n):
            x, y = a[j][i], b[j][i]
            same = x == y or (math.isnan(x) and math.isnan(y))
            exact += same
            if name == "time":
                ok = same
            else:
                ok = same or abs(x - y) <= rtol * max(abs(x), abs(y)) + atol
                if not same and max(abs(x), abs(y)) > 0:
                    worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
            if not ok and len(problems) < 10:
                problems.append(f"row {i} column {name!r}: fmpy {x!r} vs hess {y!r}")
    return problems, worst, exact


def main():
    args = parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = args.keep or tmp
        os.makedirs(out_dir, exist_ok=True)
        fmpy_csv = os.path.join(out_dir, "fmpy.csv")
        hess_csv = os.path.join(out_dir, "hess.csv")
        run_fmpy(args, fmpy_csv)
        run_hess(args, hess_csv)
        problems, worst, exact = compare(fmpy_csv, hess_csv, args.rtol, args.atol)
        identical = open(fmpy_csv).read() == open(hess_csv).read()
        rows = len(load_table(hess_csv)[1][0])
        if problems:
            print(f"MISMATCH ({args.fmu}, input {args.input}):")
            for p in problems:
                print("  " + p)
            sys.exit(1)
        print(f"agree: {rows} rows, {exact} values bit-identical, worst relative difference {worst:.3g}, "
              f"CSV files {'byte-identical' if identical else 'differ in text only'}")


if __name__ == "__main__":
    main()
