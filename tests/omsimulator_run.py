"""Runs an .ssp in OMSimulator through its Python API and writes what it read and ran as JSON.

Run in a subprocess by tests/test_omsimulator.py: OMSimulator aborts the process on some import
errors (std::logic_error, exit 134). The API is the C API's Python binding (oms_importFile, the
same import as the OMSimulator command and Lua's oms_importFile): OMSimulator.capi in 3.0, the
OMSimulator class before it.
usage: python omsimulator_run.py SSP STOP_TIME RESULT.csv OUT.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

OK = 0  # oms_status_ok


def api() -> Any:
    try:
        from OMSimulator.capi import capi  # OMSimulator 3.0
    except ImportError:
        from OMSimulator import OMSimulator as capi  # earlier releases
    return capi()


def main(argv: list[str]) -> int:
    ssp, stop, result, out = argv[0], float(argv[1]), argv[2], Path(argv[3])
    oms = api()
    model, status = oms.importFile(ssp)
    report: dict[str, Any] = {"model": model, "import": status, "version": oms.getVersion()}
    if status != OK:
        out.write_text(json.dumps(report))
        return 1
    system = f"{model}.{model}"  # export-ssp names the root system as the SSD
    report["step"], report["step_status"] = oms.getFixedStepSize(system)
    report["system_type"], _ = oms.getSystemType(system)
    calls = [
        ("setResultFile", lambda: oms.setResultFile(model, result, 1)),
        ("setLoggingInterval", lambda: oms.setLoggingInterval(model, 0.0)),
        ("setStopTime", lambda: oms.setStopTime(model, stop)),
        ("instantiate", lambda: oms.instantiate(model)),
        ("initialize", lambda: oms.initialize(model)),
        ("simulate", lambda: oms.simulate(model)),
        ("terminate", lambda: oms.terminate(model)),
    ]
    for name, call in calls:
        report[name] = call()
        if report[name] != OK:
            break
    report["time"], _ = oms.getTime(model)
    oms.delete(model)
    out.write_text(json.dumps(report))
    return 0 if all(report.get(name) == OK for name, _ in calls) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
