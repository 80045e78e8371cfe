import numpy as np
import pytest
from matplotlib.figure import Figure

import hopperflow as hf
from hopperflow import InputError, plotting
from hopperflow.validation import figures


@pytest.fixture(scope="module")
def sols():
    return {mu: {m: hf.solve(mu, m) for m in hf.MODELS} for mu in (0.1, 0.3, 1.0)}


def _labels(ax):
    return [line.get_label() for line in ax.get_lines()]


def test_figure2_panels_axes_and_series(sols):
    fig = figures.figure2(sols[0.3])
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 4
    xlabels = [ax.get_xlabel() for ax in axes]
    assert "K" in xlabels[0] and "A_{rr}" in xlabels[1] and "f" in xlabels[2]
    assert "sigma" in xlabels[3]
    assert all("r/r_0" in ax.get_ylabel() for ax in axes[::2])
    assert [ax.get_title(loc="left")[:3] for ax in axes] == ["(a)", "(b)", "(c)", "(d)"]
    assert _labels(axes[0]) == ["with NSD", "without NSD", "HGT"]
    assert _labels(axes[1]) == ["with NSD", "without NSD"]  # HGT has no fabric
    # r on the vertical axis, outlet at the bottom
    assert axes[0].get_ylim() == (1.0, 10.0)
    line = axes[3].get_lines()[0]
    assert np.array_equal(line.get_ydata(), sols[0.3]["nsd"].r)
    assert np.array_equal(line.get_xdata(), sols[0.3]["nsd"].sigma_rr)
    # DEM range marked in panel (c)
    spans = [p for p in axes[2].patches if "DEM" in p.get_label()]
    assert len(spans) == 1
    span = spans[0]
    assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((0.150, 0.389))
    assert len(fig.legends) == 1


def test_same_style_for_a_model_everywhere(sols):
    figs = [figures.figure2(sols[0.3]), figures.figure3(sols)]
    for fig in figs:
        for ax in fig.axes:
            for line in ax.get_lines():
                for style in plotting.MODEL_STYLE.values():
                    if line.get_label() == style["label"]:
                        assert line.get_color() == style["color"]
                        assert (
                            line.get_linestyle()
                            == {"-": "-", "--": "--", ":": ":"}[style["linestyle"]]
                        )


def test_figure3_layout(sols):
    fig = figures.figure3(sols)
    axes = fig.axes
    assert len(axes) == 4
    titles = [ax.get_title(loc="left") for ax in axes]
    assert titles[0].startswith("(a)") and "0.1" in titles[0] and "1" in titles[1]
    assert "K" in axes[0].get_xlabel() and "K" in axes[1].get_xlabel()
    assert "sigma" in axes[2].get_xlabel() and "sigma" in axes[3].get_xlabel()
    assert all(len(ax.get_lines()) == 3 for ax in axes)


def test_flow_rate_figure_secondary_axis():
    mu = np.linspace(0, 1, 11)
    V = {m: hf.flow_rate(mu, m) for m in hf.MODELS}
    fig = plotting.flow_rate_figure(mu, V, 30.0, r1=10.0)
    ax = fig.axes[0]
    assert ax.get_title() == r"30-degree cone, $\hat r_1$ = 10"  # the curves' r1
    labels = _labels(ax)
    assert labels[:3] == ["with NSD", "without NSD", "HGT"]
    assert any("0.58" in lab for lab in labels)
    assert "mu" in ax.get_xlabel() and "V" in ax.get_ylabel()
    sec = [c for c in ax.child_axes]
    assert len(sec) == 1 and "C" in sec[0].get_ylabel()
    # the measured-C line sits at V_hat = 0.58 / (pi / (4 sqrt(2 sin 30)))
    meas = next(line for line in ax.get_lines() if "0.58" in line.get_label())
    assert meas.get_ydata()[0] == pytest.approx(0.58 * 4 / np.pi)


def test_save_is_complete_atomic_and_deterministic(sols, tmp_path):
    fig = figures.figure2(sols[0.3])
    paths = plotting.save_figure(fig, tmp_path / "fig2", ("png", "pdf", "svg"))
    assert [p.suffix for p in paths] == [".png", ".pdf", ".svg"]
    png, pdf, svg = (p.read_bytes() for p in paths)
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and png.rstrip().endswith(b"IEND\xaeB`\x82")
    assert pdf.startswith(b"%PDF") and pdf.rstrip().endswith(b"%%EOF")
    assert svg.rstrip().endswith(b"</svg>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig2.pdf", "fig2.png", "fig2.svg"]
    # the same figure written the same way gives the same bytes (no dates, fixed salts)
    again = plotting.save_figure(figures.figure2(sols[0.3]), tmp_path / "b", ("png", "pdf", "svg"))
    assert [p.read_bytes() for p in again] == [png, pdf, svg]


def test_failed_save_leaves_nothing(sols, tmp_path, monkeypatch):
    fig = figures.figure2(sols[0.3])

    def broken(*args, **kwargs):
        args[0].write(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(RuntimeError):
        plotting.save_figure(fig, tmp_path / "x", ("png",))
    assert list(tmp_path.iterdir()) == []


def test_bad_format_and_quantity(sols, tmp_path):
    with pytest.raises(InputError, match="unknown figure format 'jpg'"):
        plotting.save_figure(figures.figure2(sols[0.3]), tmp_path / "x", ("jpg",))
    with pytest.raises(InputError, match="unknown quantity"):
        plotting.plot_profiles([sols[0.3]["nsd"]], ("Z",))


def _pdf_page_size(path):
    import re

    box = re.search(rb"/MediaBox \[ *([\d.]+) ([\d.]+) ([\d.]+) ([\d.]+) *\]", path.read_bytes())
    return float(box.group(3)) / 72, float(box.group(4)) / 72  # inches


@pytest.mark.parametrize("geometry", ["cone", "wedge"])
def test_every_paper_figure_is_one_column_wide(tmp_path, geometry):
    from hopperflow.validation import sun_sundaresan_2012 as paper
    from hopperflow.validation.report import build_figures, write_figures

    paths = write_figures(build_figures(paper.solutions(geometry)), tmp_path, ("pdf",))
    assert len(paths) == 3
    for path in paths:
        width, height = _pdf_page_size(path)
        assert 3.3 < width <= plotting.COLUMN_WIDTH + 1e-6, path.name
        assert height < 6.5


def test_wedge_figure2_adds_the_out_of_plane_ratio():
    sols = {m: hf.solve(0.3, m, geometry="wedge") for m in hf.MODELS}
    fig = figures.figure2(sols)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 5
    assert "K_z" in axes[4].get_xlabel()
    assert _labels(axes[4]) == ["with NSD", "without NSD"]  # HGT cannot predict sigma_zz


def test_flow_rate_figure_marks_beverloo_for_the_cone_only():
    mu = np.linspace(0, 1, 11)
    for geometry, expected in (("cone", 1), ("wedge", 0)):
        V = {m: hf.flow_rate(mu, m, geometry=geometry) for m in hf.MODELS}
        ax = plotting.flow_rate_figure(mu, V, geometry=geometry).axes[0]
        assert sum("Beverloo" in lab for lab in _labels(ax)) == expected
        # the degree sign as text, not a spaced math superscript
        assert "$\\alpha$ = 30° [-]" in ax.child_axes[0].get_ylabel()
