"""`v2i2v report`: the figures and the Markdown page of a tiny real batch."""

import pandas as pd
from PIL import Image
from typer.testing import CliRunner

from v2i2v.cli import app

runner = CliRunner()


def test_report_writes_the_figures_and_the_page(tmp_path):
    batch = tmp_path / "eval"
    res = runner.invoke(app, ["evaluate", "--sites", "campus", "--controllers", "rule", "--seeds", "0",
                              "--passages", "2", "--delay", "0.05,0.1", "--workers", "2", "--out", str(batch)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["report", str(batch)])
    assert res.exit_code == 0, res.output
    report = batch / "report"
    for name in ("fig8_campus.png", "bars.png", "delay_sweep.png"):
        with Image.open(report / name) as image:
            assert image.size[0] > 800 and image.size[1] > 400  # a real figure, not an empty canvas
            assert sum(1 for c in image.convert("L").histogram() if c) > 10
        assert f"({name})" in (report / "report.md").read_text()
    page = (report / "report.md").read_text()
    table = pd.read_csv(batch / "table.csv")
    assert page.count("| campus | rule |") == len(table) == 2
    assert "delay0.05" not in page and "| 100 | 0 |" in page


def test_report_names_a_folder_that_is_no_batch(tmp_path):
    res = runner.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code != 0 and "has no table.csv" in res.output
