"""`conedea paper --quick` end to end: every file is there and every statement was evaluated."""

import json

import pytest

from conedea.cli import main


@pytest.mark.slow
def test_paper_quick_end_to_end(tmp_path, fmus, monkeypatch, capsys):
    folder = next(iter(fmus.values())).parent
    (tmp_path / "fmus").mkdir()
    (tmp_path / "fmus" / "n5").symlink_to(folder)
    monkeypatch.setenv("CONEDEA_FMU_DIR", str(tmp_path / "fmus"))
    out = tmp_path / "results"
    code = main(["paper", "--quick", "--out", str(out), "--workers", "2", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    keys = [f["key"] for f in summary["figures"]]
    assert keys == ["fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "sound", "air"]
    for fig in summary["figures"]:
        assert fig["error"] is None, fig["error"]
        assert fig["files"], fig["key"]
        for name in fig["files"]:
            assert (out / name).stat().st_size > 0, name
        for s in fig["statements"]:
            assert s["ours"] and s["claim"]
            assert s["holds"] in (True, False, None)
    judged = [s for f in summary["figures"] for s in f["statements"] if s["holds"] is not None]
    assert len(judged) >= 20
    report = (out / "report.md").read_text()
    assert report.count("![") >= 12 and "statements of the paper hold" in report
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == report.count("![")  # self-contained
    assert sum(1 for f in summary["figures"] if f["key"] == "sound" for n in f["files"] if n.endswith(".wav")) == 6


def test_a_failing_figure_is_reported_and_the_others_kept(tmp_path, monkeypatch, table1):
    from conedea.report import paper

    def broken(ctx):
        raise RuntimeError("deliberately broken")

    broken.__name__ = "fig3"
    monkeypatch.setattr(paper, "FIGURES", [paper.fig2, broken])
    summary = paper.run_paper(table1, tmp_path, quick=True, progress=False)
    assert summary["figures"][0]["error"] is None and summary["figures"][1]["error"].endswith("deliberately broken")
    assert (tmp_path / "fig2a_profiles.png").exists() and (tmp_path / "fig3_error.txt").exists()
    assert "This figure failed" in (tmp_path / "report.md").read_text()
