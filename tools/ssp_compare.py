"""Run fmpy's own SSP master (fmpy.ssp.simulation.simulate_ssp) on a system and compare every
column with a result table written by `hess simulate SYSTEM.ssp`.

usage: ssp_compare.py SYSTEM.ssp HESS_RESULT.csv STOP_TIME STEP_SIZE [--tolerance REL]

Prints the worst relative difference per column and overall; exits 1 if the column names or
order, the row count, or any value differs by more than the tolerance (default 1e-9, relative to
max(|fmpy value|, 1)). Wall-clock columns (controller.solve_time) are reported, not compared.
"""
import sys

import numpy as np
from fmpy.ssp.simulation import simulate_ssp

WALL_CLOCK = {"controller.solve_time"}


def main():
    ssp, csv, stop, step = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
    tol = float(sys.argv[sys.argv.index("--tolerance") + 1]) if "--tolerance" in sys.argv else 1e-9
    ref = simulate_ssp(ssp, stop_time=stop, step_size=step)
    with open(csv) as f:
        header = [h.strip('"') for h in f.readline().strip().split(",")]
    ours = np.genfromtxt(csv, delimiter=",", skip_header=1, dtype=float)
    ours = ours.reshape(-1, len(header))
    names = list(ref.dtype.names)
    ok = True
    if header != names:
        print("column names differ:\n fmpy %s\n hess %s" % (names, header))
        return 1
    if len(ref) != len(ours):
        print("rows: fmpy %d, hess %d" % (len(ref), len(ours)))
        return 1
    worst, worst_name, bitwise = 0.0, None, True
    for j, name in enumerate(names):
        a = np.asarray(ref[name], dtype=float)
        b = ours[:, j]
        if name in WALL_CLOCK:
            print("%-28s (wall clock, not compared)" % name)
            continue
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        bitwise &= bool(same.all())
        rel = np.where(same, 0.0, np.abs(a - b) / np.maximum(np.abs(a), 1.0))
        m = float(np.nanmax(rel)) if len(rel) else 0.0
        if not np.isfinite(rel).all():
            m = float("inf")
        if m > worst:
            worst, worst_name = m, name
        if m > tol:
            ok = False
            k = int(np.nanargmax(rel))
            print("%-28s worst %.3e at row %d (t = %r): fmpy %r, hess %r" % (name, m, k, ref["time"][k], a[k], b[k]))
    print("rows %d, columns %d, worst relative difference %.3e (%s), bit-identical: %s"
          % (len(ref), len(names), worst, worst_name, bitwise))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
