"""Identification of the twin itself (issue 3, issue 12 item 5): excite → identify, and the
round trip calibrate → excite → identify lands on the θ that the physics implies."""

import json

import numpy as np
import pytest

from wheelchair_twin.identification.api import identify
from wheelchair_twin.pipeline.cli.main import main
from wheelchair_twin.twin.chair import ChairParameters, theta_of_parameters
from wheelchair_twin.twin.dynamics import THETA_55KG, THETA_125KG

#: MuJoCo's contact effect on θ4, relative: the top of the 20–60 ppm that stiffer solimp
#: moved it between (test_calibration_round_trip)
CONTACT_BIAS = 6e-5


def assert_reproduces(got: np.ndarray, implied: np.ndarray) -> None:
    """θ1, θ2, θ4, θ6 within 2 %, θ3, θ5 within ±0.002 of the physics-implied θ."""
    rel = np.abs(got / implied - 1)
    assert np.all(rel[[0, 1, 3, 5]] <= 0.02), (got, implied, rel)
    assert np.all(np.abs(got - implied)[[2, 4]] <= 0.002), (got, implied)


def test_excite_log_identifies_the_twins_own_theta(tmp_path, capsys):
    log = tmp_path / "excite.mcap"
    assert main(["excite", "--out", str(log), "--duration", "300", "--seed", "3"]) == 0
    res = identify([log])
    assert res.ok, res.problems
    assert res.window == pytest.approx(0.02) and res.encoder_step == pytest.approx(0.002)
    assert res.delay == 0.0 and res.delay_source == "log"
    assert_reproduces(res.theta, theta_of_parameters(ChairParameters()))
    assert res.fit_percent["u"] >= 99 and res.fit_percent["w"] >= 99


@pytest.mark.slow
@pytest.mark.parametrize("name, published", [("55 kg", THETA_55KG), ("125 kg", THETA_125KG)])
def test_calibration_round_trip(tmp_path, capsys, name, published):
    """Both published chairs (Martins et al. 2008): calibrate the twin to them, excite it
    300 s (seed 4), identify: the achieved θ — what the calibrated chair's physics
    implies, which is not the requested θ where no physical chair has it (θ4, θ6 < 1) —
    is recovered within 2 % / ±0.002 (the issue's target), θ1, θ2, θ3, θ5, θ6 within two
    95 % half-widths of it, and θ4 within two half-widths and ``CONTACT_BIAS``.

    θ4 is biased high by a contact effect of MuJoCo's that the interval does not cover
    (the twin's 65536-tick encoders are nearly noise-free; a pure semi-implicit-Euler
    model of the same θ gives 8 ppm; stiffer solimp moved it between 20 and 60 ppm
    without a trend). Measured (z = (identified − implied) / 95 % half-width): seed 4,
    numpy's AVX-512 loops (AMD Zen 5), 55 kg z = 0.4, 0.3, −0.7, 1.0, 0.4, 0.3 and
    125 kg z = −0.0, −1.1, −1.3, 1.1, 0.7, −0.9; the same with numpy's AVX2 loops
    (``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"``), whose calibrated chair differs in
    Ie's fifth digit and so excites differently (its tip limit), 55 kg z4 = 2.1 (60 ppm)
    and 125 kg 1.5, the other five within ±1.2; seeds 5–8, z4 from 0.4 to 1.4. The
    excitation's realisation moves θ4 by about one half-width.
    """
    theta_json = tmp_path / "theta.json"
    theta_json.write_text(json.dumps({"theta": published.tolist()}))
    chair = tmp_path / "chair.xml"
    assert main(["calibrate", str(theta_json), "--out", str(chair)]) == 0
    out = capsys.readouterr().out
    achieved = np.array([float(line.split()[2]) for line in out.splitlines()
                         if line.startswith("θ")])
    from wheelchair_twin.twin.calibrate import calibrate

    res_cal = calibrate(published)
    np.testing.assert_allclose(achieved, res_cal.theta_achieved, atol=6e-5)  # as printed
    implied = theta_of_parameters(res_cal.parameters)
    log = tmp_path / "cal.csv"
    assert main(["excite", "--chair", str(chair), "--out", str(log), "--seed", "4"]) == 0
    out = tmp_path / "id.json"
    assert main(["identify", str(log), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    got = np.array(doc["theta"])
    ci = np.array(doc["ci95"])
    print(f"\n{name}: implied {np.round(implied, 5)}\n   identified {np.round(got, 5)}")
    assert doc["ok"] and doc["delay"]["source"] == "log"
    assert_reproduces(got, implied)
    half = (ci[:, 1] - ci[:, 0]) / 2
    z = (got - implied) / half
    assert np.all(np.abs(z[[0, 1, 2, 4, 5]]) <= 2), z
    assert -2 * half[3] <= got[3] - implied[3] <= 2 * half[3] + CONTACT_BIAS * implied[3], z
