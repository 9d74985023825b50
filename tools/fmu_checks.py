#!/usr/bin/env python3
"""Checks of the packaged plant FMU with fmpy, the reference importer.

usage: fmu_checks.py FMU {validate|ranges|closed-form|two-instances|state-across-processes}
       fmu_checks.py FMU same-results OTHER_FMU

Each check prints what it compared and exits non-zero on the first mismatch. The closed form is
written here independently of the Rust physics (same equations, numpy), from the parameters read
out of modelDescription.xml.
"""
import math
import os
import zipfile
import subprocess
import sys
import tempfile

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def starts(md):
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"}


def vrs(md):
    return {v.name: v.valueReference for v in md.modelVariables}


def check_validate(fmu):
    problems = validate_fmu(fmu)
    if problems:
        fail("fmpy validate reported:\n  " + "\n  ".join(problems))
    print("fmpy validate: no problems")


def check_ranges(fmu):
    """The min/max that fmpy reads are what the FMU enforces: every start inside; at each bound
    fmi2SetReal accepts the bound and refuses the next double outside it."""
    md = read_model_description(fmu)
    d = extract(fmu)
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    edges = 0
    for v in params:
        lo = float(v.min) if v.min is not None else -math.inf
        hi = float(v.max) if v.max is not None else math.inf
        if not lo <= float(v.start) <= hi:
            fail(f"{v.name}: start {v.start} outside [{lo}, {hi}]")
        for bound, outside in ((lo, math.nextafter(lo, -math.inf)), (hi, math.nextafter(hi, math.inf))):
            if not math.isfinite(bound):
                continue
            s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=f"ranges_{v.name}")
            s.instantiate()
            s.setReal([v.valueReference], [bound])  # raises if refused
            try:
                s.setReal([v.valueReference], [outside])
                fail(f"{v.name} = {outside!r} accepted, outside the declared [{lo!r}, {hi!r}]")
            except Exception as e:  # fmpy raises FMICallException on fmi2Error
                if "FMICallException" not in type(e).__name__:
                    raise
            if s.getReal([v.valueReference])[0] != bound:
                fail(f"{v.name}: a refused value changed the parameter")
            s.freeInstance()
            edges += 1
    unbounded = [v.name for v in params if v.min is None or v.max is None]
    if not edges or unbounded != ["K0", "K1", "K2", "K3", "K4"]:
        fail(f"{edges} bounds checked; parameters without a declared range: {unbounded}")
    print(f"ranges: {len(params)} Real parameters, {edges} declared bounds enforced exactly by fmi2SetReal")


# Piecewise constant currents (A): (t_start, i_b, i_sc); changes fall on every grid used below.
SEGMENTS = [(0.0, 120.0, -80.0), (10.0, -60.0, 150.0), (20.0, 0.0, 0.0), (30.0, 200.0, -240.0)]
STOP = 40.0


def input_table():
    rows = []
    for k, (t, i_b, i_sc) in enumerate(SEGMENTS):
        rows.append((t, i_b, i_sc))
        t_end = SEGMENTS[k + 1][0] if k + 1 < len(SEGMENTS) else STOP
        rows.append((t_end, i_b, i_sc))  # repeated timestamps at a change: a jump
    return np.array(rows, dtype=[("time", np.float64), ("i_b", np.float64), ("i_sc", np.float64)])


def ocv(p, z):
    # Corrected eq. 3: the ln z term enters with a minus sign.
    return p["K0"] - p["K1"] / z - p["K2"] * z - p["K3"] * math.log(z) + p["K4"] * math.log(1 - z)


def closed_form(p, t):
    """States at time t under SEGMENTS (exact: coulomb counting, RC exponential, linear SC)."""
    soc_b, soc_c, vc_b, vc_c = p["soc_b_start"], p["soc_cell_start"], 0.0, 0.0
    v_sc = p["soc_sc_start"] * p["v_sc_max"]
    i_b = i_sc = 0.0
    for k, (t0, i_b, i_sc) in enumerate(SEGMENTS):
        t1 = SEGMENTS[k + 1][0] if k + 1 < len(SEGMENTS) else math.inf
        if t < t0:
            break
        h = min(t, t1) - t0
        i_c = p["cell_current_scale"] * i_b
        soc_b -= p["eta_pack"] * i_b * h / (3600 * p["q_b_pack"])
        soc_c -= p["eta_cell"] * i_c * h / (3600 * p["q_cell"])
        e_b, e_c = math.exp(-h / p["tau_pack"]), math.exp(-h / p["tau_cell"])
        vc_b = e_b * vc_b + p["r_t_pack"] * (1 - e_b) * i_b
        vc_c = e_c * vc_c + p["r_t_cell"] * (1 - e_c) * i_c
        v_sc -= h * i_sc / p["c_sc"]
        if t < t1:
            break
    i_c = p["cell_current_scale"] * i_b
    return {
        "soc_b": soc_b,
        "soc_cell": soc_c,
        "v_c_cell": vc_c,
        "v_sc": v_sc,
        "v_b": p["n_series"] * ocv(p, soc_b) - p["r_s_pack"] * i_b - vc_b,
        "v_cell_true": ocv(p, soc_c) - p["r_s_cell"] * i_c - vc_c,
        "v_t": v_sc - p["r_sc"] * i_sc,
    }


def check_closed_form(fmu):
    md = read_model_description(fmu)
    p = starts(md)
    names = ["soc_b", "soc_cell", "v_c_cell", "v_sc", "v_b", "v_cell_true", "v_t"]
    worst = 0.0
    for h in (1.0, 0.25, 2.5):
        r = simulate_fmu(fmu, stop_time=STOP, output_interval=h, input=input_table(), output=names)
        for row in r:
            t = row["time"]
            # fmpy records outputs at t_k before setting the inputs of step k, so at a change
            # the terminal voltages still see the previous segment's currents: compare states
            # everywhere and terminal voltages away from the changes.
            at_change = any(abs(t - s[0]) < 1e-9 for s in SEGMENTS[1:])
            expected = closed_form(p, t)
            for n in names:
                if at_change and n in ("v_b", "v_cell_true", "v_t"):
                    continue
                e, a = expected[n], row[n]
                err = abs(a - e) / max(abs(e), 1e-3)
                worst = max(worst, err)
                if err > 1e-12:
                    fail(f"h={h} t={t}: {n} = {a!r}, closed form {e!r} (relative error {err:.3e})")
        print(f"closed form, output interval {h} s: {len(r)} samples x {len(names)} outputs match")
    print(f"closed form: worst relative error {worst:.2e} (tolerance 1e-12)")


def slave(fmu_dir, md, name):
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmu_dir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


OUTS = ["v_b", "soc_b", "v_cell", "soc_cell", "v_sc", "v_t", "e_b_internal", "e_sc_internal", "e_loss", "e_delivered"]


def drive(s, v, i_b, i_sc, t0, n, h=0.5):
    rows = []
    for k in range(n):
        t = t0 + k * h
        s.setReal([v["i_b"], v["i_sc"]], [i_b(t), i_sc(t)])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)  # raises on error
        rows.append(s.getReal([v[o] for o in OUTS]))
    return rows


def check_two_instances(fmu):
    md = read_model_description(fmu)
    v = vrs(md)
    d = extract(fmu)
    a, b = slave(d, md, "a"), slave(d, md, "b")
    ra, rb = [], []
    for k in range(200):  # interleaved, different inputs
        ra += drive(a, v, lambda t: 100 * math.sin(0.1 * t), lambda t: 50.0, k * 0.5, 1)
        rb += drive(b, v, lambda t: -80.0, lambda t: 120 * math.cos(0.05 * t), k * 0.5, 1)
    alone = slave(d, md, "alone")
    ralone = drive(alone, v, lambda t: 100 * math.sin(0.1 * t), lambda t: 50.0, 0.0, 200)
    for s in (a, b, alone):
        s.terminate()
        s.freeInstance()
    if ra != ralone:
        fail("instance a differs from the same run alone: instances interfere")
    if ra == rb:
        fail("instances a and b gave the same outputs for different inputs")
    print("two instances in one process: 200 interleaved steps identical to a run alone (bit for bit)")


def check_state_across_processes(fmu):
    md = read_model_description(fmu)
    v = vrs(md)
    d = extract(fmu)
    i_b = lambda t: 60 + 40 * math.sin(0.2 * t)
    i_sc = lambda t: -30 * math.cos(0.3 * t)
    s = slave(d, md, "saver")
    drive(s, v, i_b, i_sc, 0.0, 50)
    state = s.getFMUstate()
    data = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    expected = drive(s, v, i_b, i_sc, 25.0, 50)
    with tempfile.TemporaryDirectory() as tmp:
        blob = os.path.join(tmp, "state.bin")
        with open(blob, "wb") as f:
            f.write(bytes(data))
        out = subprocess.run([sys.executable, __file__, fmu, "restore", blob], capture_output=True, text=True)
        if out.returncode != 0:
            fail("restoring process failed:\n" + out.stdout + out.stderr)
        got = [[float.fromhex(x) for x in line.split()] for line in out.stdout.strip().splitlines()]
    exp = [[float(x).hex() for x in row] for row in expected]
    if [[float(x).hex() for x in row] for row in got] != exp:
        fail("the state restored in another process does not continue identically")
    print(f"FMU state: {len(data)} bytes serialized, restored in another process, 50 further steps identical (bit for bit)")


def restore(fmu, blob):
    md = read_model_description(fmu)
    v = vrs(md)
    s = slave(extract(fmu), md, "restorer")
    with open(blob, "rb") as f:
        state = s.deSerializeFMUstate(f.read())
    s.setFMUstate(state)
    s.freeFMUstate(state)
    rows = drive(s, v, lambda t: 60 + 40 * math.sin(0.2 * t), lambda t: -30 * math.cos(0.3 * t), 25.0, 50)
    for row in rows:
        print(" ".join(float(x).hex() for x in row))


def check_same_results(fmu, other):
    """The same model with another binary (the portable build vs the native one) gives the same
    results byte for byte: fmpy simulations of every output, and a serialized FMU state."""
    md = read_model_description(fmu)
    binary = f"binaries/linux64/{md.coSimulation.modelIdentifier}.so"
    with zipfile.ZipFile(fmu) as a, zipfile.ZipFile(other) as b:
        if a.read("modelDescription.xml") != b.read("modelDescription.xml"):
            fail("the two FMUs have different model descriptions")
        if a.read(binary) == b.read(binary):
            fail(f"the two FMUs contain the same {binary}: nothing to compare")
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    runs = [
        ("closed-form inputs, h = 1 s", dict(output_interval=1.0)),
        ("closed-form inputs, h = 0.25 s", dict(output_interval=0.25)),
        # Drift, fade and louder noise with another seed exercise exp/log/sqrt paths too.
        ("h = 0.5 s, seed 7, drift and fade", dict(output_interval=0.5, start_values={
            "seed": 7, "v_cell_noise_std": 0.005, "resistance_growth_per_hour": 0.5,
            "capacity_fade_per_hour": 0.2})),
    ]
    samples = 0
    for name, options in runs:
        ra, rb = (simulate_fmu(f, stop_time=STOP, input=input_table(), output=outputs, **options) for f in (fmu, other))
        if ra.dtype != rb.dtype or ra.tobytes() != rb.tobytes():
            fail(f"{name}: the results differ")
        samples += len(ra)
    states = []
    for f in (fmu, other):
        s = slave(extract(f), md, "compare")  # same modelDescription.xml, checked above
        rows = drive(s, vrs(md), lambda t: 60 + 40 * math.sin(0.2 * t), lambda t: -30 * math.cos(0.3 * t), 0.0, 200)
        state = s.getFMUstate()
        states.append((rows, bytes(s.serializeFMUstate(state))))
        s.freeFMUstate(state)
        s.terminate()
        s.freeInstance()
    (rows_a, state_a), (rows_b, state_b) = states
    if [[float(x).hex() for x in r] for r in rows_a] != [[float(x).hex() for x in r] for r in rows_b]:
        fail("200 driven steps differ")
    if state_a != state_b:
        fail("the serialized FMU states differ")
    print(f"same results with both binaries: {len(runs)} fmpy simulations ({samples} samples x {len(outputs)} outputs), "
          f"200 driven steps and a {len(state_a)}-byte serialized state, identical byte for byte")


def main():
    if len(sys.argv) < 3:
        fail(__doc__)
    fmu, check = sys.argv[1], sys.argv[2]
    if check == "restore":
        return restore(fmu, sys.argv[3])
    if check == "same-results":
        return check_same_results(fmu, sys.argv[3])
    {
        "validate": check_validate,
        "ranges": check_ranges,
        "closed-form": check_closed_form,
        "two-instances": check_two_instances,
        "state-across-processes": check_state_across_processes,
    }[check](fmu)


if __name__ == "__main__":
    main()
