#!/usr/bin/env python3
"""The FMI 3.0 archives of both FMUs against their FMI 2.0 twins, in fmpy (the reference
importer) — the binaries are the same, so every number must be too.

    fmi3_checks.py validate FMU3...
    fmi3_checks.py plant PLANT2 PLANT3 [--steps N] [--seed S]
    fmi3_checks.py system PLANT2 CONTROLLER2 PLANT3 CONTROLLER3 [--steps N] [--arm CODE]
    fmi3_checks.py simulate PLANT2 PLANT3

`validate`: fmpy's validation of each model description (FMI 3.0 rules).
`plant`: FMU2Slave and FMU3Slave step the plant with the same held pseudo-random inputs (a seed,
printed) and a changed parameter; every Float64 output and `time` after every step must be
bit-identical to the FMI 2.0 Real output; halfway, the FMI 3.0 state is taken, serialized,
deserialized into a new state and restored after 50 further steps: the steps redone from it must
repeat the first run bit for bit.
`system`: plant and controller in a closed loop (Gauss-Seidel at 0.2 s: the controller steps on
the plant's outputs, the plant on the controller's command), once with the FMI 2.0 pair and once
with the FMI 3.0 pair; `--arm` sets the controller's arm (FMI 2.0 Integer code, FMI 3.0
Enumeration through fmi3SetInt64) and reads it back. Every Real output of both but the wall-clock
`solve_time` must be bit-identical.
`simulate`: fmpy.simulate_fmu of each plant with the same input table and output interval: equal
result tables.

Exit status 0 on agreement, 1 with the first differences otherwise.
"""
import argparse
import math
import os
import random
import sys
import tempfile

try:
    import numpy as np
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    from fmpy.validation import validate_fmu
except ImportError as e:  # never skip: tell the user how to fix it
    sys.exit(f"fmpy is not importable ({e}): run tools/setup.sh")

# Wall-clock outputs, which no two runs share.
TIMINGS = {"solve_time"}
REAL = {"Real", "Float64"}


class Slave:
    """One FMU of either standard, instantiated and in initialization mode at t = 0, with the
    calls both standards have in common by name."""

    def __init__(self, fmu, name, tmp):
        self.md = read_model_description(fmu)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        unzipped = extract(fmu, unzipdir=os.path.join(tmp, name))
        common = dict(
            unzipDirectory=unzipped,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        if self.fmi3:
            self.fmu = FMU3Slave(guid=self.md.guid, **common)  # fmpy passes it as instantiationToken
            self.fmu.instantiate()
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu = FMU2Slave(guid=self.md.guid, **common)
            self.fmu.instantiate()
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [
            v.name
            for v in self.md.modelVariables
            if v.causality == "output" and v.type in REAL and v.name not in TIMINGS
        ]

    def get(self, names):
        vrs = [self.vr[n] for n in names]
        return self.fmu.getFloat64(vrs) if self.fmi3 else self.fmu.getReal(vrs)

    def set(self, names, values):
        vrs = [self.vr[n] for n in names]
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vrs, list(values))

    def set_choice(self, name, code):
        vr = [self.vr[name]]
        if self.fmi3:
            self.fmu.setInt64(vr, [code])
            return self.fmu.getInt64(vr)[0]
        self.fmu.setInteger(vr, [code])
        return self.fmu.getInteger(vr)[0]

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def differences(label, a, b, names, step):
    bad = [(n, x, y) for n, x, y in zip(names, a, b) if x != y and not (math.isnan(x) and math.isnan(y))]
    for n, x, y in bad[:5]:
        print(f"{label}: step {step}: {n}: FMI 2.0 {x!r}, FMI 3.0 {y!r}")
    return bool(bad)


def check_validate(args):
    for fmu in args.fmus:
        md = read_model_description(fmu)
        if md.fmiVersion != "3.0":
            sys.exit(f"{fmu}: fmiVersion is {md.fmiVersion}, not 3.0")
        problems = validate_fmu(fmu)
        if problems:
            sys.exit(f"{fmu}: fmpy validate reported:\n  " + "\n  ".join(problems))
        print(f"{fmu}: FMI 3.0, fmpy validate: no problems")
    return True


def check_plant(args):
    print(f"fmi3_checks plant: seed {args.seed} (rerun with --seed {args.seed})")
    rng = random.Random(args.seed)
    inputs = [(rng.uniform(-150.0, 150.0), rng.uniform(-120.0, 120.0)) for _ in range(args.steps)]
    h, half = 0.5, args.steps // 2
    with tempfile.TemporaryDirectory() as tmp:
        two, three = Slave(args.plant2, "p2", tmp), Slave(args.plant3, "p3", tmp)
        for s in (two, three):
            s.set(["soc_b_start"], [0.7])
            s.fmu.exitInitializationMode()
        names = two.outputs
        first, saved = [], None
        for k, (i_b, i_sc) in enumerate(inputs):
            if k == half:
                state = three.fmu.getFMUState()
                saved = three.fmu.deserializeFMUState(three.fmu.serializeFMUState(state))
                three.fmu.freeFMUState(state)
            for s in (two, three):
                s.set(["i_b", "i_sc"], [i_b, i_sc])
                s.step(k * h, h)
            a, b = two.get(names), three.get(names)
            if differences("plant", a, b, names, k):
                return False
            if three.fmu.getFloat64([three.vr["time"]])[0] != (k + 1) * h:
                sys.exit(f"plant: FMI 3.0 time after step {k} is not {(k + 1) * h}")
            if k >= half:
                first.append(b)
            if k == half + 50:
                break
        three.fmu.setFMUState(saved)
        for j, (i_b, i_sc) in enumerate(inputs[half : half + len(first)]):
            three.set(["i_b", "i_sc"], [i_b, i_sc])
            three.step((half + j) * h, h)
            if differences("plant (restored)", first[j], three.get(names), names, half + j):
                return False
        three.fmu.freeFMUState(saved)
        for s in (two, three):
            s.close()
    print(
        f"plant: {half + 51} steps of {h} s, {len(names)} outputs and time, bit-identical in FMI 2.0 "
        f"and FMI 3.0; {len(first)} steps redone from a serialized FMI 3.0 state, bit-identical"
    )
    return True


# The loop's connections: plant output -> controller input, and the command back.
TO_CONTROLLER = [("soc_b", "soc_b"), ("v_sc", "v_sc"), ("i_cell", "i_cell"), ("v_cell", "v_cell"), ("v_b", "v_b")]
TO_PLANT = [("i_b", "i_b"), ("i_sc", "i_sc")]


def closed_loop(plant_fmu, controller_fmu, args, tmp, tag):
    plant, controller = Slave(plant_fmu, f"plant{tag}", tmp), Slave(controller_fmu, f"controller{tag}", tmp)
    if args.arm is not None:
        back = controller.set_choice("arm", args.arm)
        if back != args.arm:
            sys.exit(f"system: {tag}: arm read back as {back}, set {args.arm}")
    for s in (plant, controller):
        s.fmu.exitInitializationMode()
    h, rows = 0.2, []
    for k in range(args.steps):
        t = k * h
        controller.set([c for _, c in TO_CONTROLLER], plant.get([p for p, _ in TO_CONTROLLER]))
        controller.step(t, h)
        plant.set([p for _, p in TO_PLANT], controller.get([c for c, _ in TO_PLANT]))
        plant.step(t, h)
        rows.append(plant.get(plant.outputs) + controller.get(controller.outputs))
    names = plant.outputs + controller.outputs
    plant.close()
    controller.close()
    return names, rows


def check_system(args):
    with tempfile.TemporaryDirectory() as tmp:
        names, two = closed_loop(args.plant2, args.controller2, args, tmp, "2")
        names3, three = closed_loop(args.plant3, args.controller3, args, tmp, "3")
    if names != names3:
        sys.exit(f"system: the outputs differ by name: {names} vs {names3}")
    for k, (a, b) in enumerate(zip(two, three)):
        if differences("system", a, b, names, k):
            return False
    # A loop that never moved would agree trivially.
    i_b = [row[names.index("i_b")] for row in two]
    if max(abs(x) for x in i_b) == 0.0:
        sys.exit("system: the controller commanded no battery current in the whole run")
    arm = f", arm {args.arm} set and read back in both" if args.arm is not None else ""
    print(
        f"system: {args.steps} steps of 0.2 s closed loop{arm}, {len(names)} outputs of both FMUs, "
        "bit-identical in FMI 2.0 and FMI 3.0"
    )
    return True


def check_simulate(args):
    t = np.arange(0.0, 600.0, 10.0)
    signals = np.array(
        list(zip(t, 40.0 * np.sin(t / 37.0), 25.0 * np.cos(t / 23.0))),
        dtype=[("time", np.float64), ("i_b", np.float64), ("i_sc", np.float64)],
    )
    common = dict(stop_time=600.0, output_interval=0.5, input=signals)
    r2, r3 = simulate_fmu(args.plant2, **common), simulate_fmu(args.plant3, **common)
    if r2.dtype.names != r3.dtype.names or len(r2) != len(r3):
        sys.exit(f"simulate: tables differ in shape: {r2.dtype.names} x {len(r2)} vs {r3.dtype.names} x {len(r3)}")
    bad = [n for n in r2.dtype.names if not np.array_equal(r2[n], r3[n])]
    if bad:
        print(f"simulate: columns differ: {bad}")
        return False
    print(
        f"simulate: fmpy.simulate_fmu, {len(r2)} rows x {len(r2.dtype.names)} columns, "
        "bit-identical in FMI 2.0 and FMI 3.0"
    )
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="check", required=True)
    v = sub.add_parser("validate")
    v.add_argument("fmus", nargs="+")
    pl = sub.add_parser("plant")
    pl.add_argument("plant2")
    pl.add_argument("plant3")
    pl.add_argument("--steps", type=int, default=1000)
    pl.add_argument("--seed", type=int, required=True)
    sy = sub.add_parser("system")
    for name in ("plant2", "controller2", "plant3", "controller3"):
        sy.add_argument(name)
    sy.add_argument("--steps", type=int, default=3000)
    sy.add_argument("--arm", type=int)
    si = sub.add_parser("simulate")
    si.add_argument("plant2")
    si.add_argument("plant3")
    args = p.parse_args()
    ok = {"validate": check_validate, "plant": check_plant, "system": check_system, "simulate": check_simulate}[
        args.check
    ](args)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
