"""The run plots (seiko_drake.plots), the grid heat-map's cell text and the figure
scripts' legends, on synthetic logs (no simulation)."""
import types

import numpy as np
import pytest

from seiko_drake import plots
from seiko_drake.grid_summary import _text_color
from seiko_drake.layout import default_layout
from seiko_drake.scenario import load_scenario

from test_scenario_cli import ROOT


def _logs(robot, lay, T=300):
    t = np.arange(T) * 0.01
    rng = np.random.default_rng(0)
    lambda_d = np.zeros((T, lay.wrench_size))
    for s in lay:
        lambda_d[:, s.normal] = 440.0 if s.is_plane else 20.0
    cs = np.zeros((T, 3 * lay.count))
    cs[:, :lay.count] = [1.0 if s.is_plane else 0.0 for s in lay]
    cs[150:, lay.index("left_hand")] = 1.0
    cs[150:, 2 * lay.count + lay.index("left_hand")] = 1.0
    return {
        "time": t, "lambda_d": lambda_d,
        "lambda_read": lambda_d + rng.normal(0, 2.0, lambda_d.shape),
        "lambda_flex": lambda_d.copy(), "contact_state": cs,
        "joint_torque": rng.normal(0, 5.0, (T, robot.n)),
        "effector_position": np.zeros((T, 3 * lay.count)),
        "effector_position_d": np.zeros((T, 3 * lay.count)),
    }


@pytest.fixture
def figures(monkeypatch, robot, tmp_path):
    """write_plots of far_reach (a hand load attached at 5 s) with a fall at 2.5 s:
    {file name: (figure, title)}."""
    saved = {}

    def save(fig, path, plt, title):
        saved[path.name] = (fig, title)
        fig.suptitle(title)

    monkeypatch.setattr(plots, "_save", save)
    scenario = load_scenario(ROOT / "diagrams" / "far_reach.yaml")
    scenario.station.model_errors.hand_loads[0].time_s = 1.0
    lay = default_layout()
    built = types.SimpleNamespace(scenario=scenario, pipeline=object(), layout=lay,
                                  station=types.SimpleNamespace(robot=robot))
    plots.write_plots(tmp_path, built, _logs(robot, lay), {"fell_at_s": 2.5})
    yield saved
    import matplotlib.pyplot as plt
    plt.close("all")


def test_every_plot_has_a_title_and_frames_in_its_force_labels(figures):
    assert {"forces.png", "torque_ratios.png", "feet_tangential.png",
            "effector_positions.png"} <= set(figures)
    for name, (fig, title) in figures.items():
        assert title.startswith("far_reach: "), name
        for ax in fig.axes:
            label = ax.get_ylabel()
            if "[N]" in label:
                assert "frame" in label, (name, label)


def test_forces_have_an_error_panel_under_each_contact(figures):
    fig, _ = figures["forces.png"]
    labels = [ax.get_ylabel() for ax in fig.axes]
    # Two feet and the left hand: force, error, force, error, force, error.
    assert len(labels) == 6
    assert all("error" in label for label in labels[1::2])
    assert "left_foot f_n\nin sole frame [N]" == labels[0]
    assert labels[4].startswith("left_hand f_n\nin contact frame")
    low, high = fig.axes[1].get_ylim()
    assert high - low < 40.0          # the +-2 N noise, not squeezed into 0..450 N


def test_max_torque_ratio_is_drawn_last_and_distinct(figures):
    fig, _ = figures["torque_ratios.png"]
    lines = [ln for ln in fig.axes[0].get_lines() if not ln.get_label().startswith("_")]
    joints = [ln for ln in lines if ln.get_label().endswith("_joint")]
    top = next(ln for ln in lines if ln.get_label() == "max over joints")
    assert top.get_linestyle() == "--" and top.get_linewidth() > joints[0].get_linewidth()
    assert top.get_zorder() > max(ln.get_zorder() for ln in joints)


def test_load_and_fall_are_marked_on_every_time_axis(figures):
    for name, (fig, _) in figures.items():
        for ax in fig.axes:
            xs = sorted(round(ln.get_xdata()[0], 6) for ln in ax.get_lines()
                        if ln.get_linestyle() == "-." and len(set(ln.get_xdata())) == 1)
            assert xs == [1.0, 2.5], (name, ax.get_ylabel())
        labels = fig.axes[0].get_legend_handles_labels()[1]
        assert "fall detected" in labels and any("kg on" in s for s in labels), name


def test_heatmap_text_is_black_on_light_and_white_on_dark_cells():
    import matplotlib
    cmap = matplotlib.colormaps["RdYlGn"]
    assert _text_color(cmap(0.0)) == "white"      # dark red
    assert _text_color(cmap(1.0)) == "white"      # dark green
    assert _text_color(cmap(0.5)) == "black"      # pale yellow
    assert _text_color((1.0, 1.0, 1.0, 1.0)) == "black"


def test_single_trial_legend_has_no_trial_count():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from seiko_drake.experiments import plot_trials
    logs = {"time": np.arange(3.0), "x": np.arange(3.0)}
    fig, ax = plt.subplots()
    plot_trials(ax, [types.SimpleNamespace(logs=logs)], lambda L: L["x"], label="measured")
    plot_trials(ax, [types.SimpleNamespace(logs=logs)] * 3, lambda L: L["x"], label="other")
    assert [ln.get_label() for ln in ax.get_lines()][:2] == ["measured", "other (3 trials)"]
    plt.close(fig)
