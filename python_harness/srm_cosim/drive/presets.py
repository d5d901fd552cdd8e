"""Named parameter sets of the drive (`srm-cosim run --preset bench`, a map's `preset = "bench"`,
`export-ssp --preset bench`): the plant's converter, DC link and current sensor, and the
controller's sampling chain, as one choice. "ideal" is every FMU's own defaults (today's drive);
"bench" is a plausible test bench for this machine's class, each value with where it comes from
(docs/plant.md, docs/controller.md, docs/study.md).

A preset's values go beneath the map's own parameters and `--set`: what a user sets wins."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import model_description


@dataclass(frozen=True)
class Setting:
    value: float | int
    source: str  # where the value comes from, for the docs and `info`


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    plant: dict[str, Setting] = field(default_factory=dict)
    controller: dict[str, Setting] = field(default_factory=dict)

    def parameters(self, role: str) -> dict[str, Any]:
        table = self.plant if role == "plant" else self.controller if role == "controller" else {}
        return {name: s.value for name, s in table.items()}


IGBT = "600 V / 20 A discrete trench IGBT, datasheet order of magnitude"

BENCH = Preset(
    "bench",
    "a 300 V lab bench for a 1 kW 12/8 SRM: discrete 600 V IGBTs and diodes, a soft rectified link, "
    "closed-loop Hall current sensors on a 12-bit ADC, a 1024-line encoder",
    plant={
        "V_T0": Setting(0.9, f"IGBT collector-emitter threshold ({IGBT}: V_CE(sat) about 1.5 V at 15 A)"),
        "r_T": Setting(0.04, f"IGBT slope resistance ({IGBT})"),
        "V_F0": Setting(0.9, "fast recovery diode threshold, 600 V / 15 A class"),
        "r_F": Setting(0.03, "fast recovery diode slope resistance, 600 V / 15 A class"),
        "t_dead": Setting(1e-6, "gate driver interlock and propagation delay, 0.5..2 us typical"),
        "E_on": Setting(0.3e-3, f"turn-on energy at 300 V, 10 A ({IGBT}, scaled from 400 V, 20 A)"),
        "E_off": Setting(0.25e-3, f"turn-off energy at 300 V, 10 A ({IGBT})"),
        "E_rr": Setting(0.08e-3, "diode reverse-recovery energy at 300 V, 10 A (fast recovery diode)"),
        "U_sw_ref": Setting(300.0, "the energies above are quoted at the link voltage"),
        "I_sw_ref": Setting(10.0, "and at 10 A, about the phase current at 5 N.m"),
        "R_dc": Setting(0.5, "source impedance of a bridge-rectified lab supply with its cabling"),
        "C_dc": Setting(470e-6, "one 470 uF / 400 V electrolytic link capacitor (0.5..1 uF per W)"),
        "f_sense": Setting(20e3, "Hall sensor (about 200 kHz) behind a 20 kHz anti-aliasing RC filter"),
    },
    controller={
        "i_gain": Setting(1.01, "closed-loop Hall sensor and burden resistor: about 1 % gain error in all"),
        "i_offset": Setting(0.05, "Hall sensor offset after calibration, about 0.2 % of a 25 A rating"),
        "i_noise_rms": Setting(0.02, "sensor and ADC input noise, about 1.4 LSB of the ADC below"),
        "adc_bits": Setting(12, "a microcontroller's 12-bit ADC"),
        "adc_range": Setting(30.0, "+-30 A full scale, the machine tables' current range"),
        "noise_seed": Setting(1, "any seed: the runs are reproducible bit for bit"),
        "encoder_counts": Setting(10000, "a 2500-line incremental encoder read in quadrature"),
        "speed_filter_tau": Setting(2e-3, "speed filter of 2 ms (20 periods) on the M-method estimate"),
    },
)

IDEAL = Preset("ideal", "every FMU's own defaults: lossless switches, a stiff link, exact sensors")

PRESETS = {p.name: p for p in (IDEAL, BENCH)}


def preset_named(name: str, label: str = "--preset") -> Preset:
    if name not in PRESETS:
        raise UserError(f"{label} {name!r}: no such preset; expected one of {', '.join(sorted(PRESETS))}")
    return PRESETS[name]


def apply_preset(cmap: ConnectionMap, preset: Preset) -> ConnectionMap:
    """The map with the preset's values beneath each role's FMU parameters (the map's own win)."""
    fmus = dict(cmap.fmus)
    for role in ("plant", "controller"):
        name = cmap.fmu_of(role)
        values = preset.parameters(role)
        if name is None or not values:
            continue
        spec = fmus[name]
        declared = {v.name for v in model_description(spec.path).modelVariables if v.causality == "parameter"}
        missing = [n for n in values if n not in declared]
        if missing:
            raise UserError(
                f"preset {preset.name}: the {role} '{spec.path.name}' has no parameter {', '.join(missing)}; "
                "the preset is made for srm-cosim's SRMPlant and DPTCController"
            )
        fmus[name] = replace(spec, parameters={**values, **spec.parameters})
    return replace(cmap, fmus=fmus, preset=preset.name)
