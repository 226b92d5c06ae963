"""Fig. 6 and Fig. 7 as people read them: every line in a legend, legends off the data, one
y-scale for the panels compared by eye, units, markers explained, SVG next to PNG."""

from __future__ import annotations

import pytest
from synthetic_session import SyntheticSession, write_session

from session_analysis.figures import fig6_figure
from session_analysis.session_data import load_session
from session_analysis.statistics import analyse_session
from session_analysis.summary import write_results


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    bag = tmp_path_factory.mktemp("fig") / "subject1"
    write_session(bag, SyntheticSession())
    return analyse_session(load_session(bag))


def test_fig6_every_line_labelled_legends_outside_and_b_c_on_one_scale(result):
    import matplotlib.pyplot as plt

    fig = fig6_figure(result)
    try:
        fig.canvas.draw()
        ax_j, ax_g, ax_b, ax_c = fig.axes
        for ax in (ax_j, ax_g):
            legend = ax.get_legend()
            assert legend is not None
            # every data line of the panel is in its legend (the stance group by its first line)
            drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1 and ln.get_linestyle() != "None"
                     and ln.get_xdata()[0] != ln.get_xdata()[-1]]
            texts = [t.get_text() for t in legend.get_texts()]
            labelled = [ln for ln in drawn if not ln.get_label().startswith("_")]
            grey = [ln for ln in drawn if ln.get_color() == "0.6"]
            assert len(labelled) + max(0, len(grey) - 1) == len(drawn), texts
            # the legend box lies right of the axes: off the data
            box, frame = legend.get_window_extent(), ax.get_window_extent()
            assert box.x0 >= frame.x1, (box, frame)
        texts = [t.get_text() for t in ax_g.get_legend().get_texts()]
        assert any("stance" in t for t in texts) and "intervention mode" in texts, texts
        assert ax_b.get_ylim() == ax_c.get_ylim()
        gmax = max(max(result.g_max_intervention["T-1"]), max(result.g_max_intervention["T-4"]))
        assert ax_b.get_ylim()[1] >= gmax
        assert all("[1/deg]" in ax.get_ylabel() for ax in (ax_g, ax_b, ax_c)) and "[deg]" in ax_j.get_ylabel()
    finally:
        plt.close(fig)


def test_figures_written_as_png_and_svg_with_units_and_markers_explained(result, tmp_path):
    summary = write_results([result], tmp_path)
    assert summary["figures"] == ["fig6_training_progress.png", "fig7_group.png"]
    for name in summary["figures"]:
        png, svg = tmp_path / name, (tmp_path / name).with_suffix(".svg")
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert svg.read_text().lstrip().startswith("<?xml") and "<svg" in svg.read_text()
    fig7 = (tmp_path / "fig7_group.svg").read_text()  # text kept as text in the SVG
    assert "(1/deg)/session" in fig7 and "%/session" in fig7  # the unit of B1 and of B2
    assert "Bonferroni-adjusted p &lt; 0.0001" in fig7 and "±1 SE" in fig7  # the markers explained
    assert "intervention on-time (right axis)" in fig7
