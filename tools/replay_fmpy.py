#!/usr/bin/env python3
"""Replay a closed-loop arm written by `hess run`/`hess reproduce` through fmpy and compare.

usage: replay_fmpy.py ARM_DIR [--fmu FMU] [--rtol 1e-9]

ARM_DIR holds plant.json (FMU, seed, start values), applied_inputs.csv and samples.csv. The script
instantiates the same FMU with fmpy, applies the same start values, and at every recorded
communication point sets the applied inputs, reads the outputs, compares them with the Rust
orchestrator's samples, and steps to the next point. Exits non-zero on the first mismatch.
"""
import argparse
import csv
import json
import math
import os
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

# samples.csv column -> FMU output name
COMPARED = {
    "v_b": "v_b",
    "soc_b": "soc_b",
    "soc_sc": "soc_sc",
    "v_sc": "v_sc",
    "i_cell": "i_cell",
    "v_cell": "v_cell",
    "soc_cell": "soc_cell",
    "r_s_cell": "r_s_cell_actual",
    "q_cell_ah": "q_cell_actual",
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("arm_dir")
    ap.add_argument("--fmu")
    ap.add_argument("--rtol", type=float, default=1e-9)
    args = ap.parse_args()
    plant = json.load(open(os.path.join(args.arm_dir, "plant.json")))
    fmu = args.fmu or plant["fmu"]
    samples = list(csv.DictReader(open(os.path.join(args.arm_dir, "samples.csv"))))
    if not samples:
        sys.exit("FAIL: no samples to replay")
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="replay")
    s.instantiate()
    for name, value in plant["start_values"].items():
        s.setReal([vr[name]], [float(value)])
    s.setInteger([vr["seed"]], [int(plant["seed"])])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out_names = list(COMPARED.values())
    out_vrs = [vr[n] for n in out_names]
    worst = 0.0
    for k, row in enumerate(samples):
        t, h = float(row["t"]), float(row["h"])
        s.setReal([vr["i_b"], vr["i_sc"]], [float(row["i_b"]), float(row["i_sc"])])
        got = dict(zip(out_names, s.getReal(out_vrs)))
        for col, name in COMPARED.items():
            ours, ref = float(row[col]), got[name]
            err = abs(ours - ref) / max(abs(ref), 1e-12)
            worst = max(worst, err)
            if not err <= args.rtol:
                sys.exit(f"FAIL: sample {k} t={t}: {col} = {ours!r} (hess) vs {ref!r} (fmpy), relative error {err:.3e}")
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    s.terminate()
    s.freeInstance()
    print(f"replayed {len(samples)} samples x {len(COMPARED)} outputs through fmpy: worst relative difference {worst:.2e} (tolerance {args.rtol:g})")


if __name__ == "__main__":
    main()
