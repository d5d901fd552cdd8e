"""The engine's data: a Base (what every point shares), a Point (one run), its Outcome
(wherever it ran) and its Row (the outcome with its place in the run), and the figures of merit
a row reports (FIGURES, figures_of)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.drive.run import DriveRun
from srm_cosim.drive.scenario import Scenario

FIGURES = (
    "T_avg",
    "K_pk",
    "K_rms",
    "I_cu",
    "i_peak",
    "speed_error",
    "periods",
    "window",
    "T_min",
    "switching_kHz",
    "fallback_share",
)
FIGURE_UNITS = {
    "T_avg": "N.m",
    "K_pk": "%",
    "K_rms": "%",
    "I_cu": "A",
    "i_peak": "A",
    "speed_error": "rpm",
    "periods": "",
    "window": "s",
    "T_min": "N.m",
    "switching_kHz": "kHz",
    "fallback_share": "",
}


@dataclass(frozen=True)
class Base:
    """What every point of a run shares: the map (its FMU paths on this machine) and the options
    of run_drive."""

    cmap: ConnectionMap
    coupling: str | None = None
    apply_scenario: bool = True
    allow_unit_mismatch: bool = False
    window: tuple[float, float] | None = None


@dataclass
class Point:
    """One run: the scenario, its parameters per FMU name (over the scenario's, as --set), the
    axis values it stands for (the row's columns) and what to bring back: "figures", "traces"
    (the recorded signals, or only `signals` of them, "FMU.VAR") or "run" (the whole DriveRun)."""

    scenario: Scenario
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)
    keep: str = "figures"
    signals: tuple[str, ...] = ()


@dataclass
class Outcome:
    """What running a point gives, wherever it ran."""

    status: str  # "ok" or "failed"
    message: str  # the FMU's message for a failed point; why there are no figures for an ok one
    figures: dict[str, float | None]
    wall_s: float
    worker: str = ""  # host:pid of the process that ran it
    traces: dict[str, dict[str, np.ndarray]] | None = None  # per FMU name, with time
    run: DriveRun | None = None

    @classmethod
    def failed(cls, message: str, wall_s: float = 0.0, worker: str = "") -> Outcome:
        """A point that did not run to its figures: the message says why."""
        return cls("failed", message, dict.fromkeys(FIGURES), wall_s, worker)


@dataclass
class Row:
    index: int
    values: dict[str, Any]
    key: str
    outcome: Outcome
    cached: bool = False
    traces_dir: Path | None = None

    @property
    def status(self) -> str:
        return self.outcome.status

    def record(self, figures: Sequence[str] = FIGURES) -> dict[str, Any]:
        """The tidy row: the axes, the figures asked for, wall time, status and message."""
        out: dict[str, Any] = {"point": self.index, **self.values}
        out.update({name: self.outcome.figures.get(name) for name in figures})
        out.update(
            wall_s=self.outcome.wall_s,
            status=self.outcome.status,
            message=self.outcome.message,
            cached=self.cached,
            key=self.key,
        )
        if self.traces_dir is not None:
            out["traces"] = str(self.traces_dir)
        return out


def figures_of(run: DriveRun) -> dict[str, float | None]:
    """The figures of merit of a run (None where it has none), as the table reports them."""
    out: dict[str, float | None] = dict.fromkeys(FIGURES)
    f = run.figures
    if f is not None:
        for name in ("T_avg", "K_pk", "K_rms", "I_cu", "i_peak", "speed_error", "periods", "window"):
            out[name] = float(getattr(f, name))
        plant = run.signals_of("plant")
        if plant is not None and run.window is not None and "T_e_min" in plant:
            out["T_min"] = float(np.min(plant["T_e_min"][run.window]))
    out["switching_kHz"] = None if run.switching_hz is None else run.switching_hz / 1e3
    out["fallback_share"] = run.fallback_share
    return out
