"""Paper behaviour on a small coarse coil: homochiral contracts, heterochiral extends on free
heating (DESIGN §2, paper Fig. 'chirality')."""

import pytest

from tcpa.config import config_from_dict
from tcpa.simulation import run

SMALL = {
    "geometry": {"coil_diameter": 3.36, "fiber_diameter": 1.0, "pitch": 2.0, "turns": 1.0},
    "twist": {"surface_angle": 42.0},
    "loading": {"load": 0.0, "T_end": 80.0, "temperature_step": 19.0, "load_increments": 1},
    "mesh": {"around": 8, "per_turn": 8, "integration": "reduced"},
    "output": {"xdmf": False, "plot": False},
}


@pytest.mark.slow
@pytest.mark.parametrize("chirality,sign", [("homochiral", -1), ("heterochiral", +1)])
def test_free_actuation_sign_follows_chirality(tmp_path, chirality, sign):
    doc = {k: dict(v) for k, v in SMALL.items()}
    doc["twist"]["chirality"] = chirality
    res = run(config_from_dict(doc), tmp_path, progress=False)
    assert res.completed
    strain = res.curve["strain_initial"].iloc[-1]
    # a clear effect, not round-off: the coarse 1-turn coil moves by more than 0.5 %
    assert sign * strain > 5e-3, strain
    # free actuation: the loaded state is the undeformed one
    assert res.curve["length"].iloc[0] == pytest.approx(res.summary["length_initial_mm"], abs=1e-9)
