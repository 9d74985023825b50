"""Drive HessController.fmu with fmpy against a plant FMU of your own (HessPlant.fmu stands in):
a fixed-step co-simulation loop written out by hand, the way a user would couple the controller
to their own plant model.

usage: controller_with_fmpy.py HessController.fmu HessPlant.fmu [STOP_TIME]

Each step of h = 0.2 s (it divides the controller's sample times, 0.2 s and 1 s): give the
controller the plant's measurements, give the plant the controller's currents, step both, read
both. The controller plays the Manhattan bus cycle itself (demand_source = manhattan, the
default); set demand_source = 1 (input) and feed `p_demand` to use your own demand.
Prints a few lines and the final SoCs and estimates.
"""
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def load(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


def main():
    controller_path, plant_path = sys.argv[1], sys.argv[2]
    stop = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
    h = 0.2
    ctl, cv = load(controller_path, "controller")
    plant, pv = load(plant_path, "plant")
    for fmu in (ctl, plant):
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
    # Parameters go between instantiate and exitInitializationMode, e.g. the arm:
    # ctl.setInteger([cv["arm"]], [1])   # 1 sic, 2 baseline, 3 mpc-minus, 4/5 mpc-plus-0.5/0.05hz
    for fmu in (ctl, plant):
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    measured = ["soc_b", "v_sc", "i_cell", "v_cell", "v_b"]
    t, k = 0.0, 0
    while t < stop - 1e-9:
        # The plant's outputs now are the controller's measurements of this instant.
        y = plant.getReal([pv[n] for n in measured])
        ctl.setReal([cv[n] for n in measured], y)
        # The controller's command now (decided one sample ago) drives the plant over [t, t + h).
        i_b, i_sc = ctl.getReal([cv["i_b"], cv["i_sc"]])
        plant.setReal([pv["i_b"], pv["i_sc"]], [i_b, i_sc])
        ctl.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t = (k + 1) * h
        k += 1
        if k % 50 == 0:
            p_b, p_sc = plant.getReal([pv["p_b"], pv["p_sc"]])
            demand, = ctl.getReal([cv["p_demand_used"]])
            print("t = %6.1f s  demand %7.2f kW  battery %7.2f kW  SC %7.2f kW  i_b %7.2f A" % (t, demand, p_b, p_sc, i_b))
    soc_b, soc_sc = plant.getReal([pv["soc_b"], pv["soc_sc"]])
    r_s, r_t, tau = ctl.getReal([cv["r_s_hat"], cv["r_t_hat"], cv["tau_hat"]])
    step, = ctl.getInteger([cv["estimator_step"]])
    print("end: SoC battery %.4f, SC %.4f; R_s^ = %.4f Ohm (step %d), R_t^ = %.4f Ohm, tau^ = %.2f s"
          % (soc_b, soc_sc, r_s, step, r_t, tau))
    for fmu in (ctl, plant):
        fmu.terminate()
        fmu.freeInstance()


if __name__ == "__main__":
    main()
