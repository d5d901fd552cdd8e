"""Runs an SSP, or one FMU, in libcosim (OSP) and writes every Real and Integer output of every
slave at every step as JSON: {slave: {"time": [...], name: [...]}}.

Run in a subprocess by the tests (libcosim crashes the process on some errors).
usage: python libcosim_ssp_run.py ssp FILE.ssp STOP_TIME OUT.json
       python libcosim_ssp_run.py fmu FILE.fmu STOP_TIME STEP OUT.json NAME=VALUE ...
"""

from __future__ import annotations

import json
import sys

from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

NS = 1_000_000_000  # libcosim's clock: integer nanoseconds


def _fmu_execution(fmu: str, step: float, settings: list[str]) -> CosimExecution:
    execution = CosimExecution.from_step_size(step_size=int(round(step * NS)))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=fmu, instance_name="drive"))
    variables = {v.name.decode(): v for v in execution.slave_variables(index)}
    for item in settings:
        name, value = item.split("=", 1)
        var = variables[name]
        if var.type == CosimVariableType.REAL.value:
            execution.real_initial_value(index, var.reference, float(value))
        else:
            execution.integer_initial_value(index, var.reference, int(value))
    return execution


def main(argv: list[str]) -> int:
    log_output_level(CosimLogLevel.WARNING)
    if argv[0] == "ssp":
        path, stop, out = argv[1], float(argv[2]), argv[3]
        execution = CosimExecution.from_ssp_file(path)
    else:
        path, stop, step, out = argv[1], float(argv[2]), float(argv[3]), argv[4]
        execution = _fmu_execution(path, step, argv[5:])
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer=observer)
    outputs = {}
    for slave in execution.slave_infos():
        kept = []
        for var in execution.slave_variables(slave.index):
            kind = CosimVariableType(var.type)
            if var.causality == CosimVariableCausality.OUTPUT.value and kind in (
                CosimVariableType.REAL,
                CosimVariableType.INTEGER,
            ):
                observer.start_time_series(slave.index, var.reference, kind)
                kept.append((var.name.decode(), var.reference, kind))
        outputs[slave.index] = (slave.name.decode(), kept)
    ok = execution.simulate_until(target_time=int(round(stop * NS)))
    report: dict[str, object] = {"ok": bool(ok), "current_time_ns": execution.status().current_time, "slaves": {}}
    count = int(stop / 1e-5) + 10  # room for every step of 10 us or longer: libcosim returns what it has
    for index, (name, kept) in outputs.items():
        signals: dict[str, list] = {}
        for var_name, reference, kind in kept:
            if kind == CosimVariableType.REAL:
                times, _, values = observer.time_series_real_samples(index, reference, 1, sample_count=count)
            else:
                times, _, values = observer.time_series_integer_samples(index, reference, 1, sample_count=count)
            signals["time_ns"] = list(times)
            signals[var_name] = list(values)
        report["slaves"][name] = signals  # type: ignore[index]
    with open(out, "w") as f:
        json.dump(report, f)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
