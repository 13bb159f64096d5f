"""People in the twin walk round the chair (twin/sim.py ``_place_person``): one whose path
leads through a chair standing still goes round it at ``PERSON_YIELD`` and arrives, rather
than standing frozen in front of it (which held a waiting chair and them both for good)."""

from __future__ import annotations

import numpy as np

from wheelchair_twin.twin.scenario import PersonPath, load
from wheelchair_twin.twin.sim import PERSON_YIELD, Twin


def _through_the_chair(sc) -> tuple[PersonPath, np.ndarray]:
    x, y, psi = (float(v) for v in sc.start)
    ahead = np.array([np.cos(psi), np.sin(psi)])
    a = np.array([x, y]) + 2.0 * ahead  # 2 m in front of the axle
    b = np.array([x, y]) - 1.0 * ahead  # 1 m behind it: the straight way is through it
    return PersonPath(np.array([[*a, 0.0], [*a, 1.0], [*b, 5.0], [*b, 1e4]]), 0.22), b


def test_a_person_whose_way_leads_through_the_chair_walks_round_it():
    sc = load("door-middle")
    person, target = _through_the_chair(sc)
    twin = Twin(sc.with_(people=[person]))
    twin.reset(0)
    gaps = []
    for _ in range(200):  # 20 s, the chair braked
        twin.step(0.0, 0.0)
        gaps.append(twin._footprint_distance(twin.data.mocap_pos[twin._person_mocap[0]][:2])
                    - person.radius)
    end = twin.data.mocap_pos[twin._person_mocap[0]][:2]
    assert np.hypot(*(end - target)) < 0.05, end
    assert min(gaps) > PERSON_YIELD - 0.02, min(gaps)
    assert not twin.truth().contacts
