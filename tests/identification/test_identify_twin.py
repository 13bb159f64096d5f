"""Identification of the twin itself (issue 3): excite → identify, and calibrate → identify."""

import json

import numpy as np
import pytest
from wheelchair_twin.identification.api import identify
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.chair import ChairParameters, theta_of_parameters
from wheelchair_twin.twin.dynamics import THETA_125KG


def test_excite_log_identifies_the_twins_own_theta(tmp_path, capsys):
    log = tmp_path / "excite.mcap"
    assert main(["excite", "--out", str(log), "--duration", "300", "--seed", "3"]) == 0
    res = identify([log], "casadi")
    theta = theta_of_parameters(ChairParameters())
    rel = np.abs(res.theta / theta - 1)
    assert np.all(rel[[0, 1, 3, 5]] <= 0.10), (res.theta, theta)
    assert res.fit_percent["u"] >= 90 and res.fit_percent["w"] >= 90


@pytest.mark.slow
def test_calibration_round_trip(tmp_path, capsys):
    theta_json = tmp_path / "theta.json"
    theta_json.write_text(json.dumps({"theta": THETA_125KG.tolist()}))
    chair = tmp_path / "chair.xml"
    assert main(["calibrate", str(theta_json), "--out", str(chair)]) == 0
    log = tmp_path / "cal.csv"
    assert main(["excite", "--chair", str(chair), "--out", str(log), "--seed", "4"]) == 0
    out = tmp_path / "id.json"
    assert main(["identify", str(log), "--json", str(out)]) == 0
    got = np.array(json.loads(out.read_text())["theta"])
    rel = np.abs(got / THETA_125KG - 1)
    assert np.all(rel[[0, 3, 5]] <= 0.05), (got, THETA_125KG)
