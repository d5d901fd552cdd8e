"""The study's bench part (docs/study.md, "On a test bench"): the bench preset (drive/presets.py)
taken apart into its effects, each alone and scaled, so the study can say what moves ripple and
copper loss, and whether any plausible combination reaches the paper's K_pk of 18-39 %."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from srm_cosim.drive.presets import BENCH

# the factors an effect's size is scaled by for the figure (1: the bench value)
SIZES = (0.5, 1.0, 2.0, 4.0)


@dataclass(frozen=True)
class Effect:
    label: str
    plant: tuple[str, ...]  # the bench preset's plant parameters that make it
    controller: tuple[str, ...]  # and its controller parameters
    size: str  # what a factor f scales, for the figure's legend

    def settings(self, factor: float = 1.0) -> tuple[dict[str, Any], dict[str, Any]]:
        """The plant's and the controller's parameters of the effect at `factor` times its bench size."""
        plant = {name: _scaled(name, BENCH.plant[name].value, factor) for name in self.plant}
        controller = {name: _scaled(name, BENCH.controller[name].value, factor) for name in self.controller}
        return plant, controller


def _scaled(name: str, value: float | int, f: float) -> float | int:
    """A bench value at f times its size: a loss, an error or a noise times f; a bandwidth and an
    encoder's counts divided by f; an ADC's LSB times f; references, ranges, seeds and filters kept."""
    if name in ("U_sw_ref", "I_sw_ref", "C_dc", "adc_range", "noise_seed", "speed_filter_tau"):
        return value
    if name == "i_gain":
        return 1.0 + (value - 1.0) * f
    if name == "f_sense":
        return value / f
    if name == "encoder_counts":
        return int(round(value / f))
    if name == "adc_bits":
        return int(round(value - math.log2(f)))
    return value * f


EFFECTS = (
    Effect("conduction drops", ("V_T0", "r_T", "V_F0", "r_F"), (), "the drops x f"),
    Effect("dead time", ("t_dead",), (), "t_dead x f (1 us)"),
    Effect("switching energy", ("E_on", "E_off", "E_rr", "U_sw_ref", "I_sw_ref"), (), "the energies x f"),
    Effect("DC link", ("R_dc", "C_dc"), (), "R_dc x f (0.5 Ohm, 470 uF)"),
    Effect("sensor bandwidth", ("f_sense",), (), "1/f_sense x f (20 kHz)"),
    Effect("sensor gain, offset", (), ("i_gain", "i_offset"), "the errors x f (1 %, 50 mA)"),
    Effect(
        "noise, ADC", (), ("i_noise_rms", "adc_bits", "adc_range", "noise_seed"), "noise and LSB x f (20 mA, 12 bit)"
    ),
    Effect("encoder", (), ("encoder_counts", "speed_filter_tau"), "the count x f (10,000 per rev, 2 ms filter)"),
)


def covers_the_preset() -> bool:
    """Every parameter of the bench preset belongs to exactly one effect (test_study checks it)."""
    plant = [n for e in EFFECTS for n in e.plant]
    controller = [n for e in EFFECTS for n in e.controller]
    return sorted(plant) == sorted(BENCH.plant) and sorted(controller) == sorted(BENCH.controller)
