"""`srm-cosim compare`'s failure figures (issue 22, item 7): a difference panel with the tolerance
band, the signal's unit from the reference case's FMU (or "unit unknown"), legends off the data."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from srm_cosim.cosim.results import write_csv
from srm_cosim.locations import fmu_path
from srm_cosim.report.traces import failure_figures
from srm_cosim.traces.compare import FileReport, Options, compare_paths, compare_traces, read_trace
from srm_cosim.traces.store import REFERENCES
from srm_cosim.traces.units import UNKNOWN, attach_units, reference_units

H = 1e-4
DRIVE = REFERENCES / "drive" / "dptc_400rpm"
needs_fmus = pytest.mark.skipif(
    not (fmu_path("SRMPlant").is_file() and fmu_path("DPTCController").is_file()), reason="the FMUs are not built"
)


# ---------------------------------------------------------------------------------- units
@needs_fmus
def test_units_come_from_the_case_fmu():
    plant = reference_units(DRIVE / "plant_ref.csv")
    controller = reference_units(DRIVE / "controller_ref.csv")
    assert plant is not None and controller is not None
    assert (plant["i[1]"], plant["psi[2]"], plant["omega"], plant["theta"]) == ("A", "Wb", "rad/s", "rad")
    assert controller["duty[1]"] == "1"
    single = reference_units(REFERENCES / "SRMPlant" / "held_400rpm_carrier" / "SRMPlant_ref.csv")
    assert single is not None and single["T_e"] == "N.m"


def test_a_plain_csv_has_no_known_unit(tmp_path):
    write_csv(tmp_path / "x_ref.csv", {"time": np.arange(3.0), "i[1]": np.zeros(3)})
    assert reference_units(tmp_path / "x_ref.csv") is None
    reports = attach_units(compare_paths(tmp_path / "x_ref.csv", tmp_path / "x_ref.csv"))
    assert reports[0].units == {}


# ---------------------------------------------------------------------------------- figures (item 7)
def _drawn(fig: Figure) -> object:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _check_layout(fig: Figure, unit: str) -> None:
    """Two panels (the signal, the difference), labels with the unit, a legend that covers no
    data, no axes and no text."""
    renderer = _drawn(fig)
    value, difference = fig.axes[:2]
    assert value.get_ylabel().endswith(f"[{unit}]") and difference.get_ylabel().endswith(f"[{unit}]")
    assert "result - reference" in difference.get_ylabel() and difference.get_xlabel() == "time [s]"
    legends = [leg for leg in [fig.legends, *(ax.get_legend() for ax in fig.axes)] if leg]
    legends = [leg for group in legends for leg in (group if isinstance(group, list) else [group])]
    assert legends, "a legend names result, reference, tolerance"
    texts = [ax.title for ax in fig.axes] + [ax.xaxis.label for ax in fig.axes] + [ax.yaxis.label for ax in fig.axes]
    texts += [label for ax in fig.axes for label in ax.get_xticklabels() + ax.get_yticklabels() if label.get_text()]
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), "the legend covers a panel"
        for text in texts:
            if text.get_visible() and text.get_text():
                assert not box.overlaps(text.get_window_extent(renderer)), f"the legend covers '{text.get_text()}'"
        assert fig.bbox.contains(box.x0, box.y0) and fig.bbox.contains(box.x1, box.y1), "the legend is cut off"


def _band_edges(ax) -> tuple[float, float]:
    """The lower and upper extent of the shaded tolerance band of a panel."""
    polys = [c for c in ax.collections if str(c.get_label()).startswith("tolerance")]
    assert polys, "the difference panel shows the tolerance band"
    ys = np.concatenate([p.vertices[:, 1] for c in polys for p in c.get_paths()])
    return float(ys.min()), float(ys.max())


def _small_error(t: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A 6 A current pulse, off by 5.9 mA over part of it: invisible at the scale of the signal."""
    reference = 6.0 * np.clip(np.sin(2 * np.pi * 50 * t), 0, None)
    result = reference + np.where((t > 0.002) & (t < 0.006), 5.9e-3, 0.0)
    return {"time": t, "i[1]": result}, {"time": t, "i[1]": reference}


@pytest.mark.parametrize("mode", ["strict", "tube"])
def test_a_failure_figure_shows_the_error_its_tolerance_and_unit_unknown(mode):
    t = np.arange(201) * H
    result, reference = _small_error(t)
    options = Options(strict=[("*", 1e-4, 1e-4)], tube=[("*", 0.0, 1e-3)])
    report = compare_traces(result, reference, options, mode, label="run/plant.csv")
    assert not report.passed
    ((name, fig),) = failure_figures([report])
    assert name == "plant_i_1.png"
    _check_layout(fig, UNKNOWN)
    difference = fig.axes[1]
    low, high = difference.get_ylim()
    assert high >= 5.9e-3 and high < 5 * 5.9e-3 and low < 0, "the difference panel is scaled to the error"
    band_low, band_high = _band_edges(difference)
    if mode == "strict":  # +- (atol + rtol |y_ref|): 1e-4 + 6e-4 at the peak
        assert band_high == pytest.approx(1e-4 + 1e-4 * 6.0, rel=1e-3) and band_low == pytest.approx(-band_high)
    else:  # dt = 0: the band is the reference +- dy
        assert (band_low, band_high) == (pytest.approx(-1e-3), pytest.approx(1e-3))
    lines = [line for line in difference.get_lines() if line.get_label() == "result - reference"]
    assert lines and np.max(lines[0].get_ydata()) == pytest.approx(5.9e-3, rel=1e-6)


@needs_fmus
def test_a_failure_figure_of_a_case_has_the_unit_of_its_fmu(tmp_path):
    plant = read_trace(DRIVE / "plant_ref.csv")
    plant["i[1]"] = plant["i[1]"] + np.where(plant["time"] > 0.002, 5.9e-3, 0.0)
    write_csv(tmp_path / "plant.csv", plant)
    reports = attach_units(compare_paths(tmp_path / "plant.csv", DRIVE / "plant_ref.csv"))
    assert isinstance(reports[0], FileReport) and reports[0].units["i[1]"] == "A"
    figures = dict(failure_figures(reports))
    _check_layout(figures["plant_i_1.png"], "A")


@needs_fmus
def test_units_of_a_recorded_case_come_from_the_fmu_its_map_names(tmp_path):
    recorded = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "reference", "--record", "short", "--output", str(tmp_path)]
        + ["--stop-time", "0.002"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert recorded.returncode == 0, recorded.stderr
    units = reference_units(tmp_path / "recorded" / "short" / "plant_ref.csv")
    assert units is not None and units["i[2]"] == "A" and units["T_e"] == "N.m"
    assert reference_units(tmp_path / "recorded" / "short" / "nobody_ref.csv") is None
