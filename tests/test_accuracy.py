"""Accuracy targets: the cheapest measured settings that meet a target, and an error estimate."""

import json

import numpy as np
import pytest

from conedea.analysis.accuracy import AccuracyError, choose, table
from conedea.cli import main
from conedea.scenes import scene_from_mapping
from conedea_plant import ConeDEA
from conedea_plant.statics import equilibrium


def test_choice_is_the_cheapest_row_that_meets_the_target():
    """Meeting a target: the row's error, or what the reference resolves if that is larger, is at most
    the target (an error below the reference's resolution is not known to be that small)."""
    conv = table()["references"]["convergence"]
    for quantity, key in (("z_disc", "error"), ("eigenfrequencies", "error"), ("thd", "error")):
        refs = [conv["thd_400"], conv["thd_2000"]] if quantity == "thd" else [conv[quantity]]
        floor = 10 * max(r["change"] for r in refs)  # ten times the reference's last change
        for target in (1e-1, 1e-2, 1e-3):
            rows = table()["quantities"][quantity]
            ok = [r for r in rows if r[key] <= target and floor <= target]
            if not ok:
                with pytest.raises(AccuracyError, match="no measured setting (reaches|is known to reach)"):
                    choose(quantity, target)
                continue
            row = choose(quantity, target)
            assert row[key] <= target and row["seconds"] == min(r["seconds"] for r in ok)
            assert row["resolved_error"] == max(row[key], floor)
    with pytest.raises(AccuracyError, match="must be a relative error"):
        choose("z_disc", 2.0)


def test_a_target_finer_than_the_reference_resolves_is_refused():
    """THD at 2 kHz: the reference's last doubling changed it by 4.4e-4, so errors under 4.4e-3 are not
    resolved; rows measured below 3e-3 exist, but a target of 3e-3 is refused, naming the resolution."""
    change = table()["references"]["convergence"]["thd_2000"]["change"]
    assert 3e-3 < 10 * change
    assert min(r["error"] for r in table()["quantities"]["thd"]) < 3e-3
    with pytest.raises(AccuracyError, match=f"resolves errors down to {10 * change:.3g} only"):
        choose("thd", 3e-3)


def test_the_table_is_current_for_the_disc_position(table1):
    """Regression guard on the stored table (labelled as such): the error it lists for the disc
    position at n = 10 is what the model gives now against its n = 400 reference."""
    row = next(r for r in table()["quantities"]["z_disc"] if r["elements"] == 10)
    ref = np.array(table()["references"]["z_disc_m"])
    model = ConeDEA(table1.replace(n=10))
    eq0 = equilibrium(model, 0.0)
    z = np.array([eq0.z_disc, equilibrium(model, 2500.0, start=eq0).z_disc])
    assert np.max(np.abs(z / ref - 1)) == pytest.approx(row["error"], rel=1e-6)


def test_modes_to_an_accuracy_report_the_refinement_and_an_estimate(capsys):
    code = main(["modes", "--bias", "1500", "--accuracy", "1e-2", "--json"])
    res = json.loads(capsys.readouterr().out)
    acc = res["accuracy"]
    assert code == 0 and 2 * acc["elements"] - 1 == len(res["coordinates"]) == len(res["shapes"][0])
    assert [lv["elements"] for lv in acc["levels"]] == [10 * 2**k for k in range(len(acc["levels"]))]
    assert len(acc["levels"]) >= 3 and 0 < res["error_estimate"] == acc["error_estimate"] <= 1e-2
    code = main(["modes", "--accuracy", "1e-2", "--elements", "5"])
    assert code == 2 and "not both" in capsys.readouterr().err
    code = main(["thd", "--accuracy", "2"])
    assert code == 2 and "--accuracy 2.0 must be a relative error in (0, 1)" in capsys.readouterr().err


def test_a_scene_with_an_accuracy_target_picks_its_elements():
    scene = scene_from_mapping({"driver": {"kind": "sine", "bias": 1500.0, "amplitude": 200.0, "frequency": 400.0},
                                "results": {"want": ["static", "modes"]}, "accuracy": {"target": 1e-2}})
    assert scene.params.n == max(choose("z_disc", 1e-2)["elements"], choose("eigenfrequencies", 1e-2)["elements"])
    assert scene.accuracy["chosen"]["elements"] == scene.params.n
