"""The report document model renders to HTML that a real browser loads."""
import json
import os

import numpy as np
import pytest

from rinscov.atomic import write_atomic
from rinscov.report.document import Figure, Section, Table, write_report

from browser import chromium_path


def _figure(directory):
    from rinscov.report.figures import save_png, series_figure
    t = np.linspace(0, 7200, 100)
    return save_png(series_figure(t, {"a": np.sin(t / 800)}, "y"), os.path.join(directory, "f.png"))


def test_markdown_and_tables(tmp_path):
    _figure(str(tmp_path))
    t = Table("headline", "Headline", ["case", "n mile"], [["single", 2.3], ["joint", 0.7]])
    out = write_report(str(tmp_path), "R", [Section("S", ["text", t, Figure("f.png", "cap")])])
    md = open(out["markdown"]).read()
    assert "| single | 2.3 |" in md and "![cap](f.png)" in md
    assert json.load(open(tmp_path / "tables" / "headline.json"))["rows"][1] == ["joint", 0.7]
    assert open(tmp_path / "tables" / "headline.csv").read().splitlines()[1] == "single,2.3"


def test_markdown_cells_keep_their_pipes(tmp_path):
    """A header such as 'max |truth|' stays one cell: every row of the table
    has as many unescaped separators as the header row."""
    import re
    t = Table("agr", "A", ["case", "max |truth - linear|"], [["a|b", 1.0]])
    md = open(write_report(str(tmp_path), "R", [Section("S", [t])])["markdown"]).read()
    rows = [line for line in md.splitlines() if line.startswith("|")]
    seps = [len(re.findall(r"(?<!\\)\|", line)) for line in rows]
    assert seps == [3, 3, 3], rows
    assert "max \\|truth - linear\\|" in rows[0]


def test_failed_write_leaves_existing_file_intact(tmp_path):
    p = str(tmp_path / "x.md")
    write_atomic(p, "good")

    class Boom:
        def __str__(self):
            raise RuntimeError

    with pytest.raises(TypeError):
        write_atomic(p, Boom())
    assert open(p).read() == "good"
    assert os.listdir(tmp_path) == ["x.md"]


@pytest.mark.skipif(chromium_path() is None, reason="Debian's chromium is not installed "
                    "(apt-get install chromium); .ci/run installs it")
def test_html_renders_in_headless_chromium(tmp_path):
    from browser import inspect_page
    _figure(str(tmp_path))
    t = Table("headline", "Headline", ["case", "n mile"], [["single", 2.3]])
    out = write_report(str(tmp_path), "R", [Section("S", [t, Figure("f.png", "cap")])])
    r = inspect_page(out["html"])
    assert r["console_errors"] == []
    assert r["images"] == 1 and r["images_ok"]
    assert "headline" in r["ids"]
