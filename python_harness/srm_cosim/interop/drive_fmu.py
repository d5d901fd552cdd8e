"""One FMU of the whole drive: plant and controller in an FMI 2.0 Co-Simulation container built by
fmu_manipulation_toolbox, wired as the default map, stepping both at 1e-4 s inside, with the
drive's inputs, outputs and parameters under clear names, and our shim as its binary in front of
the container's runtime (drive_fmu_shim; docs/interop.md)."""

from __future__ import annotations

import logging
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import MapError
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, default_map
from srm_cosim.fmi.fmu import model_description
from srm_cosim.fmi.kinds import require_co_simulation_2
from srm_cosim.interop.drive_fmu_shim import install_shim
from srm_cosim.interop.drive_fmu_units import with_units

IDENTIFIER = "SRMDrive"
STEP = 1e-4  # the container's internal step: the controller's period
# the drive's inputs: container name -> the embedded inputs it feeds (role, variable)
INPUTS = {
    "omega_ref": [("controller", "omega_ref"), ("plant", "omega_set")],  # speed reference [rad/s]
    "T_load": [("plant", "T_load")],  # load torque [N.m]
    "T_ref_in": [("controller", "T_ref_in")],  # torque reference in torque mode [N.m]
}


def _descriptions(files: dict[str, Path]) -> dict[str, ModelDescription]:
    """The model description of each FMU (role -> file), each checked to be FMI 2.0 Co-Simulation."""
    for role, path in files.items():
        if not path.is_file():
            raise MapError(f"--{role}: FMU '{path}' does not exist")
    descriptions = {role: model_description(path) for role, path in files.items()}
    for path, md in zip(files.values(), descriptions.values()):
        require_co_simulation_2(path, md, "export-fmu", "fmu_manipulation_toolbox's FMI 2.0 container embeds them")
    return descriptions


def _wire(
    container: Any, files: dict[str, Path], names: dict[str, str], descriptions: dict[str, ModelDescription]
) -> None:
    """Embeds the FMUs (role -> its file name in the container's folder) in the FMUContainer, links
    them as the default map, and exposes the drive's inputs, every output and the parameters."""
    for role in files:
        container.get_fmu(names[role])
    for c in default_map(files["plant"], files["controller"]).connections:
        container.add_link(names[c.source_fmu], c.source, names[c.target_fmu], c.target)
    for exposed, targets in INPUTS.items():
        for role, variable in targets:
            container.add_input(exposed, names[role], variable)
    for role, md in descriptions.items():
        for var in md.modelVariables:
            if var.causality == "output":
                container.add_output(names[role], var.name, var.name)
            elif var.causality == "parameter" and var.type != "String":
                # not machine_data: the container declares a String parameter without its
                # start value, which libcosim's FMI Library logs as an error
                container.add_input(f"{role}.{var.name}", names[role], var.name)


def _say(text: str) -> None:
    print(f"srm-cosim: export-fmu: {text}", file=sys.stderr)


def build_drive_fmu(
    output: str | Path,
    plant: Path = DEFAULT_PLANT,
    controller: Path = DEFAULT_CONTROLLER,
    *,
    shim: bool = True,
    shim_dir: Path | None = None,
    say: Callable[[str], None] | None = _say,
) -> Path:
    """Writes the drive FMU to `output`. Its inputs are omega_ref [rad/s] (to the controller's
    reference and the plant's held speed), T_load [N.m] and T_ref_in [N.m]; its outputs every output
    of both FMUs under their own names (i[1], T_e, omega, duty[1], ...); its parameters those of
    both as plant.<name> and controller.<name> (all but the String machine_data, so each FMU uses
    the machine data it ships). Every start value is its FMU's own: standstill, omega_ref = 0, no
    load; set omega_ref, T_load, plant.omega_0 and controller.T_ref_0 to start at an operating
    point (the container would apply a start value of an embedded input at initialization over
    the value an importer set on the container's input, so it gets none). Each platform's binary
    is our shim (from shim_dir, by default srm_cosim.locations.drive_shim_dir()), with the
    container's runtime beside it as <identifier>_container.<ext>; a platform without a shim keeps
    the container's binary and `say` (stderr by default) says so. shim=False: the container as
    fmu_manipulation_toolbox writes it. Returns the path."""
    try:
        from fmu_manipulation_toolbox.container import FMUContainer, FMUContainerError
    except ImportError:
        raise MapError("export-fmu needs fmu_manipulation_toolbox: pip install 'srm-cosim[interop]'") from None

    output = Path(output)
    files = {"plant": Path(plant), "controller": Path(controller)}
    descriptions = _descriptions(files)
    # its one warning says the plant is initialized without the duties from the loop: true, and
    # the same in our master (the plant's initial outputs do not depend on its inputs)
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory(prefix="srm_drive_fmu_") as folder:
        names = {role: f"{role}.fmu" for role in files}
        for role, path in files.items():
            shutil.copyfile(path, Path(folder) / names[role])
        try:
            container = FMUContainer(IDENTIFIER, folder, fmi_version=2)
            _wire(container, files, names, descriptions)
            container.make_fmu(f"{IDENTIFIER}.fmu", step_size=STEP)
        except FMUContainerError as exc:
            raise MapError(f"export-fmu: {exc}") from None
        built = Path(folder) / f"{IDENTIFIER}.fmu"
        with_units(built, files, INPUTS)  # the container declares none: the embedded FMUs' own
        if shim:
            install_shim(built, IDENTIFIER, shim_dir, say)
        output.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(built), output)
    return output
