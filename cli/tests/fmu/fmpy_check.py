"""FMPy (not ours) on an FMU, for cli/tests/fmu.rs. One subcommand per check; each prints JSON.

  functions FMU          the fmi3 functions FMPy's FMU3 class calls that the binary lacks
  energy FMU START_JSON  fmpy.simulate_fmu from START_JSON's start values, zero torque over the
                         default experiment, output every 10 ms: time and energy (bits)
  steps FMU IN_JSON      FMU3Slave: the start values, then one doStep per row of torques;
                         the 10 states after each step as IEEE-754 bit patterns
  parameters FMU         the start values FMPy reads for the FMU's parameters, with units
  simulate FMU IN_CSV STOP STEP
                         fmpy.simulate_fmu with IN_CSV's inputs to STOP, output every STEP:
                         each output column, time first
  log FMU                a communication step that is not a whole number of internal steps:
                         the status FMPy raises and what the FMU logged; the same with
                         logStatusError switched off; an unknown category
"""
import ctypes, json, shutil, struct, sys, tempfile, zipfile

import fmpy
from fmpy import fmi3, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

STATES = ["x", "y", "phi_x", "phi_y", "phi_z", "dx", "dy", "dphi_x", "dphi_y", "dphi_z"]


def bits(v):
    return struct.unpack("<Q", struct.pack("<d", v))[0]


def slave(path, logger=None, logging_on=False):
    md = read_model_description(path)
    unzipped = fmpy.extract(path)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="test")
    fmu.instantiate(loggingOn=logging_on, logMessage=logger)
    return fmu, refs, unzipped


def functions(path):
    names = sorted(n for n in dir(fmi3._FMU3) if n.startswith("fmi3"))
    directory = tempfile.mkdtemp()
    try:
        with zipfile.ZipFile(path) as z:
            z.extractall(directory)
        md = read_model_description(path)
        lib = ctypes.CDLL(f"{directory}/binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so")
        return {"fmpy_functions": len(names), "missing": [n for n in names if not hasattr(lib, n)]}
    finally:
        shutil.rmtree(directory)


def energy(path, start):
    result = simulate_fmu(path, start_values=start, output_interval=0.01, output=["energy"])
    return {"time": [float(t) for t in result["time"]],
            "energy": [bits(float(e)) for e in result["energy"]]}


def steps(path, spec):
    fmu, refs, unzipped = slave(path)
    try:
        fmu.enterInitializationMode(startTime=0.0)
        for name, value in spec["start"].items():
            fmu.setFloat64([refs[name]], [value])
        fmu.exitInitializationMode()
        states = [refs[n] for n in STATES]
        taus = [refs[n] for n in ("tau_1", "tau_2", "tau_3")]
        t, h, out = 0.0, spec["step"], []
        for tau in spec["torques"]:
            fmu.setFloat64(taus, tau)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            out.append([bits(v) for v in fmu.getFloat64(states)])
        fmu.terminate()
        return {"states": out}
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


def parameters(path):
    md = read_model_description(path)
    return {v.name: {"start": float(v.start), "unit": v.unit, "variability": v.variability}
            for v in md.modelVariables if v.causality == "parameter"}


def simulate(path, input_csv, stop, step):
    from contextlib import redirect_stdout
    from fmpy.util import read_csv
    # FMPy prints its warnings (inputs the file does not give) to stdout: keep it for the JSON.
    with redirect_stdout(sys.stderr):
        result = simulate_fmu(path, stop_time=stop, output_interval=step,
                              input=read_csv(input_csv))
    return {name: [float(v) for v in result[name]] for name in result.dtype.names}


def log(path):
    messages = []

    def logger(env, status, category, message):
        messages.append([status, category.decode(), message.decode()])

    fmu, refs, unzipped = slave(path, logger, logging_on=True)
    try:
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        def bad_step():
            try:
                fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0015)
                return None
            except FMICallException as e:
                return e.status

        raised = bad_step()
        logged = len(messages)
        fmu.setDebugLogging(False, ["logStatusError"])
        raised_quietly = bad_step()
        quiet = messages[logged:]
        try:
            fmu.setDebugLogging(True, ["noSuchCategory"])
            unknown = None
        except FMICallException as e:
            unknown = e.status
        fmu.freeInstance()
        return {"raised": raised, "messages": messages[:logged], "raised_quietly": raised_quietly,
                "quiet": quiet, "unknown_category": unknown}
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


if __name__ == "__main__":
    command, path = sys.argv[1], sys.argv[2]
    if command == "functions":
        out = functions(path)
    elif command == "energy":
        out = energy(path, json.loads(sys.argv[3]))
    elif command == "steps":
        with open(sys.argv[3]) as f:
            out = steps(path, json.load(f))
    elif command == "simulate":
        out = simulate(path, sys.argv[3], float(sys.argv[4]), float(sys.argv[5]))
    elif command == "parameters":
        out = parameters(path)
    else:
        out = log(path)
    json.dump(out, sys.stdout)
