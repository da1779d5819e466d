"""The vibration kind (the worked example of docs/extending.md): its force and the arm's
response, which must be linear in the amplitude and at the shaking frequency."""

from __future__ import annotations

import numpy as np
import pytest

from cpsim.kinds import KINDS
from cpsim.kinds.vibration import Vibration
from cpsim.scenario import load_scenario
from cpsim.sim import run


def test_force_is_the_sinusoid_along_the_normalised_direction():
    info = {"amplitude_n": 15.0, "frequency_hz": 5.0, "direction": [0.0, 3.0, 4.0],
            "start_s": 0.5, "stop_s": 2.0}
    assert np.allclose(Vibration.force_at(info, 0.5), 0.0)
    assert np.allclose(Vibration.force_at(info, 0.55), [0.0, 9.0, 12.0])  # quarter period
    assert np.allclose(Vibration.force_at(info, 0.65), [0.0, -9.0, -12.0])
    assert KINDS["vibration"] is Vibration


@pytest.fixture(scope="module")
def shaken():
    full = run(load_scenario("vibration"), coupling=False)
    half = run(load_scenario("vibration", {"perturbation.0.amplitude_n": 7.5}), coupling=False)
    return full, half


def test_response_is_linear_in_the_amplitude(shaken):
    full, half = (r.metrics["vibration_response_rms_rad"] for r in shaken)
    # Measured 3.5e-3 and 1.8e-3 rad (coupling off): a stiff servo on a linearised arm.
    assert full > 1e-3
    assert full / half == pytest.approx(2.0, rel=0.05)


def test_response_is_at_the_shaking_frequency(shaken):
    res = shaken[0]
    t = res.log["t"]
    sel = (t >= 0.7) & (t < 2.0)  # past the onset transient
    didx = [res.meta["joints"].index(j) for j in res.meta["driven"]]
    dev = res.log["q"][sel][:, didx] - res.log["nominal_y"][sel]
    dev = dev - dev.mean(axis=0)
    spec = np.abs(np.fft.rfft(dev, axis=0)).sum(axis=1)
    freqs = np.fft.rfftfreq(sel.sum(), d=res.meta["dt"])
    assert freqs[np.argmax(spec[1:]) + 1] == pytest.approx(5.0, abs=1.0)
    # ...and nothing of it outside the window: before onset the arm is on the nominal plan
    before = t < 0.5
    assert np.abs(res.log["q"][before][:, didx] - res.log["nominal_y"][before]).max() < 1e-3


def test_a_vibration_of_the_world_is_refused():
    from cpsim.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"perturbation\[0\]\.body: got 'world'; allowed: a "
                       r"body of the robot"):
        load_scenario("vibration", {"perturbation.0.body": "world"})
