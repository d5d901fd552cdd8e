"""Runs one FMU in libcosim (OSP) and prints its last output values as JSON.

Run in a subprocess by the tests: libcosim crashes the process when an FMU fails to
instantiate, and only logs (to stderr) what goes wrong.
usage: python libcosim_run.py FMU STOP_TIME STEP NAME=VALUE ...
"""

from __future__ import annotations

import json
import sys

from fmpy import read_model_description
from libcosimpy.CosimEnums import CosimExecutionState
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave


def main(argv: list[str]) -> int:
    fmu, stop_time, step = argv[0], float(argv[1]), float(argv[2])
    log_output_level(CosimLogLevel.WARNING)
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    execution = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    slave = CosimLocalSlave(fmu_path=fmu, instance_name="under_test")
    index = execution.add_local_slave(local_slave=slave)
    for item in argv[3:]:
        name, value = item.split("=", 1)
        var = variables[name]
        if var.type == "Real":
            execution.real_initial_value(index, var.valueReference, float(value))
        elif var.type == "Integer":
            execution.integer_initial_value(index, var.valueReference, int(value))
        elif var.type == "Boolean":
            execution.boolean_initial_value(index, var.valueReference, value.lower() == "true")
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    ok = execution.simulate_until(target_time=int(round(stop_time * 1e9)))
    status = execution.status()
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    values = observer.last_real_values(index, [v.valueReference for v in outputs])
    print(
        json.dumps(
            {
                "ok": bool(ok),
                "error_code": int(status.error_code),
                "state": int(status.state),
                "running_state": int(CosimExecutionState.RUNNING.value)
                if hasattr(CosimExecutionState, "RUNNING")
                else -1,
                "current_time": status.current_time / 1e9,
                "values": dict(zip([v.name for v in outputs], values)),
            }
        )
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
