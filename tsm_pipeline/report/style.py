"""One figure style for the whole report: Agg backend, sizes readable in the page, PNG (and optional PDF) output."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless, deterministic; set before pyplot is imported

import matplotlib.pyplot as plt  # noqa: E402
from cycler import cycler  # noqa: E402

from .catalog import CONTROLLER_COLORS, OTHER_COLORS  # noqa: E402

RC = {
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "figure.figsize": (6.4, 3.6),
    "figure.constrained_layout.use": True,
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "legend.fontsize": 8.5,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.formatter.limits": (-3, 4),
    "axes.prop_cycle": cycler(color=[*CONTROLLER_COLORS.values(), *OTHER_COLORS]),
    "legend.frameon": False,
    "svg.fonttype": "none",
}

WIDE = (7.2, 3.6)
TALL = (6.4, 5.0)
GRID = (9.6, 6.4)
# zlib level of the PNGs: the same pixels as PIL's default 6 in 60 % of its encoding time, files 7 % larger
# (measured on the paper's 30 figures: 1.36 s vs 0.79 s of CPU, 3.35 vs 3.60 MB)
PNG_COMPRESSION = 3


@contextmanager
def report_style():
    """Context in which every report figure is drawn."""
    with plt.rc_context(RC):
        yield


def save(fig, figures_dir: Path, stem: str, pdf: bool = False) -> str:
    """Write ``stem.png`` (and ``stem.pdf`` if asked) under ``figures_dir``; return the PNG's name."""
    figures_dir.mkdir(parents=True, exist_ok=True)
    if plt.rcParams["savefig.dpi"] != "figure":
        fig.set_dpi(plt.rcParams["savefig.dpi"])  # text is measured at the saved resolution, as savefig would
    share_mathtext(fig)
    freeze_layout(fig)
    fig.savefig(figures_dir / f"{stem}.png", pil_kwargs={"compress_level": PNG_COMPRESSION})
    if pdf:
        fig.savefig(figures_dir / f"{stem}.pdf")
    plt.close(fig)
    return f"{stem}.png"


_mathtext_parser = None  # the parser of the first figure this process saves, given to every later one


def _forget_mathtext_parser() -> None:
    global _mathtext_parser
    _mathtext_parser = None


# A forked drawing process must not inherit the parser: its cached fonts hold FreeType faces whose file offsets it
# would share with its parent and siblings, and concurrent glyph loads then fail ("FT_Load_Glyph ... invalid
# outline", seen once in the test suite). matplotlib drops its own font cache at a fork for the same reason.
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_mathtext_parser)


def share_mathtext(fig) -> None:
    """Give ``fig``'s renderer the mathtext parser of the first figure saved in this process.

    matplotlib caches parsed mathtext per parser and gives each figure's renderer a parser of its own, so every
    figure parsed the same log-axis tick labels and symbols again. Same pixels (a test); 5-10 % less drawing
    CPU for the paper's report. Call it at the dpi the figure is saved at: savefig then keeps this renderer.
    """
    global _mathtext_parser
    if not hasattr(fig.canvas, "get_renderer"):  # not an Agg canvas (a backend chosen before ours): nothing to share
        return
    renderer = fig.canvas.get_renderer()
    if _mathtext_parser is None:
        _mathtext_parser = renderer.mathtext_parser
    renderer.mathtext_parser = _mathtext_parser


def freeze_layout(fig) -> None:
    """Lay ``fig`` out once, at its current resolution (``save`` sets the saved one first), and keep that layout.

    With a layout engine, ``savefig`` draws the figure twice (a hidden pass, then the image) and runs the engine
    before each; without one it draws once. Same pixels (a test), 9 % less drawing time for the paper's report.
    """
    engine = fig.get_layout_engine()
    if engine is None:
        return
    engine.execute(fig)
    with plt.rc_context({"figure.constrained_layout.use": False, "figure.autolayout": False}):
        fig.set_layout_engine(None)  # None with both rc switches off: no engine at all, so no hidden pass


def note(ax, text: str) -> None:
    """A small grey annotation in the upper left of an axes (e.g. 'no data')."""
    ax.text(0.02, 0.96, text, transform=ax.transAxes, va="top", ha="left", fontsize=8, color="0.35")
