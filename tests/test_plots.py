"""The run figures show what happened: the overview spans the whole run and shows a speed step
and a load step with their references; the steady detail covers two electrical periods of the
figures-of-merit window; no axis hides its values behind an offset label."""

from __future__ import annotations

import numpy as np
import pytest

from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rad_per_s_array_to_rpm
from srm_cosim.report.drive import overview_figure, steady_figure
from srm_cosim.report.run import _figures_span, _steady_plot_window, default_plot, plot_run


@pytest.fixture(scope="module")
def step_run(plant_fmu, controller_fmu):
    scenario = Scenario(
        speed=Profile.parse("0:300,0.08:450", "--speed"), load=Profile.parse("0:2,0.16:4", "--load"), stop_time=0.24
    )
    return run_drive(scenario, plant=plant_fmu, controller=controller_fmu, progress=False)


def test_the_overview_shows_the_speed_step_and_the_load_step(step_run):
    plant, controller = step_run.result.of("plant"), step_run.result.of("controller")
    s = step_run.scenario
    fig = overview_figure(
        plant, controller, title="t", speed_ref_rpm=s.speed.sample(plant["time"]), load=s.load.sample(plant["time"])
    )
    speed_axis, torque_axis, current_axis = fig.axes
    speed, reference = speed_axis.lines[0], speed_axis.lines[1]
    t = np.asarray(speed.get_xdata())
    assert t[0] == 0.0 and t[-1] == pytest.approx(240.0)  # ms: the whole run
    assert set(np.asarray(reference.get_ydata()).tolist()) == {300.0, 450.0}
    measured = np.asarray(speed.get_ydata())
    np.testing.assert_array_equal(measured, rad_per_s_array_to_rpm(plant["omega"]))
    assert measured[t < 80].max() < 310  # before the step
    assert measured[(t > 80) & (t < 160)].max() > 445  # the rotor followed the step before the load came
    T_ref = next(line for line in torque_axis.lines if line.get_label() == "T_ref")
    np.testing.assert_array_equal(np.asarray(T_ref.get_ydata()), controller["T_ref"])  # a trace, not a constant
    load = next(line for line in torque_axis.lines if line.get_label() == "load")
    assert set(np.asarray(load.get_ydata()).tolist()) == {2.0, 4.0}
    for ax in fig.axes:
        fig.draw_without_rendering()  # a Figure without pyplot: canvas.draw() would draw nothing
        assert ax.yaxis.get_offset_text().get_text() == "", ax.get_ylabel()
    assert len(current_axis.lines) == 3


def test_the_steady_detail_covers_two_electrical_periods(plant_fmu, controller_fmu, tmp_path):
    run = run_drive(Scenario(stop_time=0.2), plant=plant_fmu, controller=controller_fmu, progress=False)
    assert default_plot(run.scenario) == "steady"
    written = plot_run(run, tmp_path)
    assert [p.name for p in written] == ["drive.png"] and written[0].stat().st_size > 20_000
    plant = run.result.of("plant")
    period = Geometry.of_fmu(plant_fmu).electrical_period
    from srm_cosim.drive.metrics import steady_window
    from srm_cosim.machine.geometry import plot_window

    window = plot_window(plant["theta"], steady_window(plant["theta"], period), period)
    fig = steady_figure(plant, run.result.of("controller"), title="t", window=window)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "phase current [A]",
        "phase torque [N.m]",
        "torque [N.m]",
        "duty command",
        "flux linkage [Wb]",
    ]
    swept = plant["theta"][window.stop - 1] - plant["theta"][window.start - 1]
    assert swept == pytest.approx(2 * period, rel=1e-3)


def test_both_figures_for_a_profile(step_run, tmp_path):
    assert default_plot(step_run.scenario) == "overview"
    written = plot_run(step_run, tmp_path, "both")
    assert sorted(p.name for p in written) == ["drive.png", "drive_overview.png"]
    with pytest.raises(ValueError, match="--plot: expected one of overview, steady, both, got 'all'"):
        plot_run(step_run, tmp_path, "all")


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


def _legends_clear_of_the_data(fig) -> None:
    """Issue 22, item 5: every legend box lies outside every panel's plotting area (it covered the
    current peaks, the duties at 1.0 and T_phase near its peak), and inside the figure."""
    renderer = _drawn(fig)
    panels = [ax.get_window_extent(renderer) for ax in fig.axes]
    page = fig.bbox
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    for legend in legends:
        box = legend.get_window_extent(renderer)
        assert not any(box.overlaps(panel) for panel in panels), (box, panels)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 + 0.5 and page.y0 <= box.y0 and box.y1 <= page.y1 + 0.5


def test_the_steady_detail_keeps_its_legends_off_the_data_and_labels_its_units(plant_fmu, controller_fmu):
    run = run_drive(Scenario(stop_time=0.3), plant=plant_fmu, controller=controller_fmu, progress=False)
    fig = steady_figure(
        run.signals_of("plant"), run.signals_of("controller"), title="t", window=_steady_plot_window(run)
    )
    _legends_clear_of_the_data(fig)
    for ax in fig.axes:
        label = ax.get_ylabel()
        assert label == "duty command" or ("[" in label and label.endswith("]")), label
    assert fig.axes[-1].get_xlabel() == "time [ms]"


def test_the_overview_shades_the_figures_window_and_keeps_its_legends_off_the_data(step_run, tmp_path):
    written = plot_run(step_run, tmp_path, "overview")
    assert written
    span = _figures_span(step_run)
    assert span is not None and 0.0 < span[0] < span[1] <= step_run.scenario.length
    fig = overview_figure(step_run.signals_of("plant"), step_run.signals_of("controller"), title="t", window_s=span)
    _legends_clear_of_the_data(fig)
    shaded = [p for ax in fig.axes for p in ax.patches if p.get_label() == "figures-of-merit window"]
    assert len(shaded) == 1  # on every panel, labelled once
    for ax in fig.axes:
        spans = [p for p in ax.patches if abs(p.get_alpha() or 1) < 0.2]
        assert spans, ax.get_ylabel()
        x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()  # axvspan: a Rectangle
        assert x0 == pytest.approx(span[0] * 1e3) and x1 == pytest.approx(span[1] * 1e3)
