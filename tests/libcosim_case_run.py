"""Runs one single-FMU reference case in libcosim (OSP) and writes every output at t_1..t_N as JSON.

Run in a subprocess by tests/test_reference_importers.py (libcosim crashes the process when an
FMU fails to instantiate). The case's .opt start values are initial values; the row k of its
_in.csv is applied before the step from t_k (an override manipulator), as the cross-check layout
means it, and the outputs are read after each step.
usage: python libcosim_case_run.py FMU CASE_FOLDER MODEL OUT.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from fmpy import read_model_description
from fmpy.util import read_csv
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from srm_cosim.traces.compare import read_options


def main(argv: list[str]) -> int:
    fmu, folder, model, out = argv[0], Path(argv[1]), argv[2], Path(argv[3])
    log_output_level(CosimLogLevel.WARNING)
    opt = read_options(folder / f"{model}_ref.opt")
    inputs = read_csv(str(folder / f"{model}_in.csv"))
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    execution = CosimExecution.from_step_size(step_size=int(round(opt.step_size * 1e9)))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="case"))
    for name, value in opt.start_values.items():
        var = variables[name]
        if var.type == "Real":
            execution.real_initial_value(index, var.valueReference, float(value))
        else:
            execution.integer_initial_value(index, var.valueReference, int(value))
    names = [n for n in inputs.dtype.names if n != "time"]
    refs = [variables[n].valueReference for n in names]
    for name, ref in zip(names, refs):
        execution.real_initial_value(index, ref, float(inputs[name][0]))
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    reals = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    integers = [v for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    rows: dict[str, list[float]] = {v.name: [] for v in (*reals, *integers)}
    steps = int(round((opt.stop_time - opt.start_time) / opt.step_size))
    for k in range(steps):
        override.slave_real_values(index, refs, [float(inputs[n][k]) for n in names])
        if not execution.step():
            print(f"libcosim: step {k} failed", file=sys.stderr)
            return 1
        for v, x in zip(reals, observer.last_real_values(index, [v.valueReference for v in reals])):
            rows[v.name].append(float(x))
        for v, x in zip(integers, observer.last_integer_values(index, [v.valueReference for v in integers])):
            rows[v.name].append(float(x))
    status = execution.status()
    out.write_text(json.dumps({"current_time_ns": int(status.current_time), "outputs": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
