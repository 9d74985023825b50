#!/usr/bin/env python3
"""The FMUs under DNV's libcosim (the Open Simulation Platform's master, through libcosimpy),
against fmpy stepping the same binaries with libcosim's conventions.

    libcosim_checks.py plant FMU [--steps N] [--step-size H] [--seed S]
    libcosim_checks.py ssp SSP [--steps N] [--step-size H] [--integer COMPONENT.NAME=VALUE ...]

`plant`: libcosim steps the plant alone, its inputs i_b and i_sc set by an override
manipulator before each step (a pseudo-random sequence of the seed, printed); fmpy's FMU2Slave
sets the same values and steps over the same communication points (libcosim's: see
`time_point`). Every Real output
after every step must be bit-identical.

`ssp`: libcosim loads the SSP natively (SystemStructure.ssd: both FMUs, their connections) and
runs its fixed-step algorithm. fmpy's FMU2Slave then runs the same system with libcosim's
conventions, which differ from fmpy's own SSP master (`fmpy.simulate_ssp`, whose connections all
start at 0.0): (1) during initialization mode every connection's value is passed once, so the
controller's first sample sees the plant's initial outputs and the plant its zero command;
(2) each step, every component steps from the same communication point with the inputs of the
previous transfer (a Jacobi scheme), then every connection is transferred; (3) time is counted
in integer nanoseconds, the step size passed is the difference of two converted points. Every Real output of
both components after every step but the controller's wall-clock `solve_time` must be
bit-identical. `--integer controller.arm=3` sets an Integer parameter in both masters before
initialization (libcosim ignores FMI 2.0 Enumeration variables, which is why the controller's
choices are Integer codes).

Exit status 0 on agreement, 1 with the first differences otherwise.
"""
import argparse
import math
import os
import random
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile

try:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
except ImportError as e:  # never skip: tell the user how to fix it
    sys.exit(f"fmpy is not importable ({e}): run tools/setup.sh")
try:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
except ImportError as e:
    sys.exit(f"libcosimpy is not importable ({e}): run tools/setup.sh")

NANOS = 1_000_000_000


def time_point(k, h):
    """libcosim's k-th communication point (s): time is kept in integer nanoseconds and
    converted at each call, and the step size passed is the difference of two converted points
    (0.6 − 0.4 = 0.19999999999999996, not 0.2)."""
    return (k * round(h * NANOS)) / NANOS



# Wall-clock outputs, which no two runs share.
TIMINGS = {"solve_time"}


def real_outputs(md):
    return [
        v
        for v in md.modelVariables
        if v.causality == "output" and v.type == "Real" and v.name not in TIMINGS
    ]


class FmpySlave:
    """One FMU instantiated by fmpy, initialized at t = 0."""

    def __init__(self, fmu, name, tmp):
        self.md = read_model_description(fmu)
        unzipped = extract(fmu, unzipdir=os.path.join(tmp, name))
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = real_outputs(self.md)

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, names, values):
        if names:
            self.fmu.setReal([self.vr[n] for n in names], list(values))

    def read_outputs(self):
        return self.fmu.getReal([v.valueReference for v in self.outputs])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def compare(label, a, b, names, step):
    bad = [(n, x, y) for n, x, y in zip(names, a, b) if x != y and not (math.isnan(x) and math.isnan(y))]
    for n, x, y in bad[:5]:
        print(f"{label}: step {step}: {n}: libcosim {x!r}, fmpy {y!r}")
    return not bad


def check_plant(args):
    seed = args.seed
    print(f"libcosim_checks plant: seed {seed} (rerun with --seed {seed})")
    log_output_level(CosimLogLevel.WARNING)
    rng = random.Random(seed)
    inputs = [(rng.uniform(-150.0, 150.0), rng.uniform(-120.0, 120.0)) for _ in range(args.steps)]
    h = args.step_size

    ex = CosimExecution.from_step_size(step_size=round(h * NANOS))
    index = ex.add_local_slave(CosimLocalSlave(fmu_path=os.path.abspath(args.path), instance_name="plant"))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    override = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=override)
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(index)}

    with tempfile.TemporaryDirectory() as tmp:
        ref = FmpySlave(args.path, "plant", tmp)
        ref.fmu.exitInitializationMode()
        names = [v.name for v in ref.outputs]
        out_vrs = [vr[n] for n in names]
        for k, (i_b, i_sc) in enumerate(inputs):
            override.slave_real_values(index, [vr["i_b"], vr["i_sc"]], [i_b, i_sc])
            if not ex.step():
                sys.exit(f"libcosim refused step {k}")
            ref.set(["i_b", "i_sc"], [i_b, i_sc])
            t0, t1 = time_point(k, h), time_point(k + 1, h)
            ref.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
            if not compare("plant", observer.last_real_values(index, out_vrs), ref.read_outputs(), names, k):
                return False
        ref.close()
    print(f"plant: {args.steps} steps of {h} s, {len(names)} Real outputs, bit-identical in libcosim and fmpy")
    return True


def connections(ssd_xml):
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    root = ET.fromstring(ssd_xml)
    components = {c.get("name"): c.get("source") for c in root.iter(f"{{{ns['ssd']}}}Component")}
    links = [
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iter(f"{{{ns['ssd']}}}Connection")
    ]
    return components, links


def transfer(slaves, links):
    """Every connection's value, read from all outputs first, then set (libcosim's order)."""
    values = [slaves[a].get([ca])[0] for a, ca, _, _ in links]
    for (_, _, b, cb), value in zip(links, values):
        slaves[b].set([cb], [value])


def check_ssp(args):
    h = args.step_size
    log_output_level(CosimLogLevel.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        ssp_dir = os.path.join(tmp, "ssp")
        with zipfile.ZipFile(args.path) as z:
            z.extractall(ssp_dir)
            components, links = connections(z.read("SystemStructure.ssd"))
        ex = CosimExecution.from_ssp_file(ssp_dir, step_size=round(h * NANOS))
        observer = CosimObserver.create_last_value()
        ex.add_observer(observer=observer)
        index = {i.name.decode(): i.index for i in ex.slave_infos()}

        slaves = {name: FmpySlave(os.path.join(ssp_dir, src), name, tmp) for name, src in components.items()}
        for setting in args.integer:
            target, value = setting.split("=", 1)
            name, variable = target.split(".", 1)
            vr = {v.name.decode(): v.reference for v in ex.slave_variables(index[name])}
            if variable not in vr:
                sys.exit(f"libcosim does not offer {target} (an FMI 2.0 Enumeration is ignored by it)")
            if not ex.integer_initial_value(index[name], vr[variable], int(value)):
                sys.exit(f"libcosim refused {setting}")
            slaves[name].fmu.setInteger([slaves[name].vr[variable]], [int(value)])
            print(f"ssp: {setting} in both masters")
        transfer(slaves, links)  # (1): once in initialization mode
        for s in slaves.values():
            s.fmu.exitInitializationMode()
        cosim_vrs = {}
        for name in slaves:
            vr = {v.name.decode(): v.reference for v in ex.slave_variables(index[name])}
            cosim_vrs[name] = [vr[v.name] for v in slaves[name].outputs]
        for k in range(args.steps):
            if not ex.step():
                sys.exit(f"libcosim refused step {k}")
            t0, t1 = time_point(k, h), time_point(k + 1, h)
            for s in slaves.values():  # (2): all from the same point
                s.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
            # The outputs as the step left them: libcosim observes them before the transfer
            # (after it, the plant's feedthrough outputs would show the next command).
            for name, s in slaves.items():
                names = [v.name for v in s.outputs]
                if not compare(name, observer.last_real_values(index[name], cosim_vrs[name]), s.read_outputs(), names, k):
                    return False
            transfer(slaves, links)
        for setting in args.integer:  # libcosim kept the setting (it ignores what it cannot set)
            target, value = setting.split("=", 1)
            name, variable = target.split(".", 1)
            vr = {v.name.decode(): v.reference for v in ex.slave_variables(index[name])}
            held = observer.last_integer_values(index[name], [vr[variable]])[0]
            if held != int(value) or slaves[name].fmu.getInteger([slaves[name].vr[variable]])[0] != int(value):
                print(f"ssp: {setting} not held: libcosim has {held}")
                return False
        for s in slaves.values():
            s.close()
    counts = ", ".join(f"{n} {len(s.outputs)}" for n, s in slaves.items())
    print(f"ssp: {args.steps} steps of {h} s, Real outputs ({counts}) bit-identical in libcosim and fmpy")
    return True


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("check", choices=["plant", "ssp"])
    p.add_argument("path")
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--step-size", type=float, default=0.2)
    p.add_argument("--seed", type=int, default=20261223)
    p.add_argument("--integer", action="append", default=[], metavar="COMPONENT.NAME=VALUE")
    args = p.parse_args()
    ok = check_plant(args) if args.check == "plant" else check_ssp(args)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
