"""Doorway detection (paper §II-B, Fig. 3) on analytic scans and on the twin's rooms."""

from __future__ import annotations

import numpy as np
import pytest

from wheelchair_twin.pipeline.bench.raycast2d import box, cast
from wheelchair_twin.pipeline.perception import doorway as dw
from wheelchair_twin.pipeline.perception.doorway import DoorParams, detect, detect_all
from wheelchair_twin.pipeline.perception.features import Features, extract
from wheelchair_twin.twin.observation import Scan


def to_chair(axle, p):
    c, s = np.cos(axle[2]), np.sin(axle[2])
    d = np.asarray(p, float) - axle[:2]
    return np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)


def wall_room(gap: tuple[float, float] | None, width=4.0, depth=5.0, t=0.12, beyond=3.0):
    """The twin's room layout: interior [0, W] × [0, D], door wall at y = D."""
    walls = [box(-t, -t, width + t, 0.0), box(-t, 0.0, 0.0, depth + t + beyond),
             box(width, 0.0, width + t, depth + t + beyond),
             box(-t, depth + t + beyond, width + t, depth + 2 * t + beyond)]
    if gap is None:
        walls.append(box(0.0, depth, width, depth + t))
    else:
        x0, x1 = gap
        if x0 > 0:
            walls.append(box(0.0, depth, x0, depth + t))
        if x1 < width:
            walls.append(box(x1, depth, width, depth + t))
    return np.concatenate(walls)


START = np.array([2.0, 1.5, np.pi / 2])
MOUNT = (0.62, 0.0)


@pytest.mark.parametrize(
    ("gap", "disp"), [((1.5, 2.4), "middle"), ((0.0, 0.9), "left"), ((3.1, 4.0), "right")]
)
def test_three_dispositions(gap, disp):
    walls = wall_room(gap)
    truth = to_chair(START, np.array([[gap[0], 5.0], [gap[1], 5.0]]))
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(20):
        sc = cast(walls, START, mount=MOUNT, rng=rng, dropout=0.02)
        d = detect(sc, extract(sc))
        assert d is not None
        assert d.disposition == disp
        errs.append(np.linalg.norm(d.midpoint - truth.mean(axis=0)))
        assert abs(d.width - 0.9) < 0.1
        # the left jamb first (as seen from the chair: larger y in the chair frame)
        assert d.jambs[0, 1] > d.jambs[1, 1]
        assert np.all(np.linalg.eigvalsh(d.covariance) > 0)
    assert np.median(errs) <= 0.03


def test_narrow_gap_and_missing_wall_are_not_doors():
    rng = np.random.default_rng(1)
    for gap in ((1.75, 2.25), (1.0, 2.6), (0.0, 1.8)):  # 0.5 m; 1.6 m; 1.8 m abutting
        sc = cast(wall_room(gap), START, mount=MOUNT, rng=rng)
        assert detect_all(sc, extract(sc)) == [], gap
    sc = cast(wall_room(None), START, mount=MOUNT, rng=rng)
    assert detect_all(sc, extract(sc)) == []


def test_chair_width_parameter():
    """A 0.7 m opening is a door for a 0.5 m chair, not for the twin's 0.62 m one."""
    sc = cast(wall_room((1.65, 2.35)), START, mount=MOUNT, rng=np.random.default_rng(2))
    f = extract(sc)
    assert detect(sc, f) is None
    d = detect(sc, f, DoorParams(chair_width=0.5))
    assert d is not None and abs(d.width - 0.7) < 0.08


def test_person_in_the_doorway_hides_it():
    walls = wall_room((1.5, 2.4))
    person = box(1.75, 4.7, 2.15, 5.1)
    sc = cast(np.concatenate((walls, person)), START, mount=MOUNT, rng=np.random.default_rng(4))
    assert detect(sc, extract(sc)) is None


def test_person_in_front_of_a_wall_is_not_a_door():
    walls = wall_room(None)
    person = box(2.8, 3.0, 3.2, 3.4)
    sc = cast(np.concatenate((walls, person)), START, mount=MOUNT, rng=np.random.default_rng(5))
    assert detect_all(sc, extract(sc)) == []


def two_door_walls():
    """The twin's room with two openings in the door wall, 0.9 m and 0.8 m wide."""
    walls = wall_room((0.6, 1.5))[:-4]  # without the door wall's right part (one box)
    return np.concatenate((walls, box(1.5, 5.0, 2.6, 5.12), box(3.4, 5.0, 4.0, 5.12)))


def test_detect_all_closest_first():
    pose = np.array([1.2, 2.0, np.pi / 2])  # nearer the left opening
    sc = cast(two_door_walls(), pose, mount=MOUNT, rng=np.random.default_rng(6))
    doors = detect_all(sc, extract(sc))
    assert len(doors) == 2
    dist = [np.linalg.norm(d.midpoint - sc.mount) for d in doors]
    assert dist[0] < dist[1]
    assert [d.disposition for d in doors] == ["middle", "middle"]
    assert np.allclose([d.width for d in doors], [0.9, 0.8], atol=0.1)
    assert detect(sc, extract(sc)).midpoint.tolist() == doors[0].midpoint.tolist()
    for d in doors:
        assert isinstance(d.width, float) and d.disposition in ("left", "middle", "right")
        assert d.midpoint.shape == (2,) and d.normal.shape == (2,)
        assert d.covariance.shape == (2, 2) and d.jambs.shape == (2, 2)
        assert np.array_equal(d.covariance, d.covariance.T)
        assert d.width == pytest.approx(np.linalg.norm(d.jambs[0] - d.jambs[1]), abs=1e-12)
        assert np.linalg.norm(d.normal) == pytest.approx(1.0) and d.normal @ d.midpoint > 0


@pytest.mark.parametrize("n", [90, 361])
def test_other_beam_counts(n):
    sc = cast(wall_room((1.5, 2.4)), START, mount=MOUNT, n=n, rng=np.random.default_rng(7))
    d = detect(sc, extract(sc))
    assert d is not None and d.disposition == "middle" and abs(d.width - 0.9) < 0.1


def test_degenerate_inputs():
    ang = np.linspace(-np.pi / 2, np.pi / 2, 181)
    for r in (np.full(181, np.inf), np.full(181, np.nan)):
        sc = Scan(0.0, r, ang, 10.0, MOUNT)
        assert detect_all(sc, extract(sc)) == []
    empty = Scan(0.0, np.zeros(0), np.zeros(0), 10.0, MOUNT)
    assert detect(empty, extract(empty)) is None
    wall = Scan(0.0, np.where(np.abs(ang) < 0.4, 2.0 / np.cos(ang), np.inf), ang, 10.0, MOUNT)
    f = extract(wall)
    assert f.n_lines == 1 and detect_all(wall, f) == []
    no_lines = Features(0.0, f.rho[:0], f.alpha[:0], f.line_cov[:0], f.endpoints[:0],
                        f.beams[:0], f.npoints[:0], np.zeros((0, 2)), np.zeros((0, 2, 2)),
                        np.zeros(0, bool), np.zeros((0, 2), int), f.xy, f.valid, f.cluster,
                        f.origin)
    assert detect_all(wall, no_lines) == []


def test_clear_reads_the_beams_strictly_between_the_jambs():
    """A doorway is clear when the beams strictly between its jambs' bearings pass
    through it: a return in front of it on a beam outside the jambs does not matter, one
    on the first beam inside does."""
    ang = np.radians(np.arange(181) - 90.0)
    lim = dw._Limits.of(DoorParams())
    half = np.radians(0.5)  # the jambs' bearings lie half way between beams
    a = 2.0 * np.array([np.cos(ang[80] - half), np.sin(ang[80] - half)])
    b = 2.0 * np.array([np.cos(ang[100] - half), np.sin(ang[100] - half)])

    def clear(obstacle_beam):
        r = np.full(181, np.inf)
        if obstacle_beam is not None:
            r[obstacle_beam] = 1.0
        hit = np.where(np.isfinite(r), r, np.nan)
        xy = hit[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
        sc = dw._Beams(r, ang, 0.0, 0.0, xy, np.isfinite(r))
        return dw._clear(sc, lim, a[0], a[1], b[0], b[1])

    assert clear(None) and clear(79) and clear(100)
    assert not clear(80) and not clear(99)


def _twin_rate(seeds, **kw):
    twin_sim = pytest.importorskip("wheelchair_twin.twin.sim")
    from wheelchair_twin.twin.scenario import random_scenario

    errs, detected, n = [], 0, 0
    for seed in seeds:
        sc = random_scenario(seed, **kw)
        tw = twin_sim.Twin(sc, seed=seed)
        obs = tw.reset()
        d = detect(obs.scan, extract(obs.scan))
        n += 1
        if d is None:
            continue
        truth = to_chair(tw.truth().axle, sc.door.midpoint)
        detected += 1
        errs.append(np.linalg.norm(d.midpoint - truth))
    return detected / n, float(np.median(errs)) if errs else np.inf


def _twin_false(seeds, **kw):
    twin_sim = pytest.importorskip("wheelchair_twin.twin.sim")
    from wheelchair_twin.twin.scenario import random_scenario

    count = 0
    for seed in seeds:
        tw = twin_sim.Twin(random_scenario(seed, **kw), seed=seed)
        obs = tw.reset()
        count += len(detect_all(obs.scan, extract(obs.scan)))
    return count


KW = dict(door_width=(0.8, 1.1), dispositions=("left", "middle", "right"),
          start_distance=(2.0, 6.0), heading_offset=np.radians(45), person_probability=0.0)


def test_twin_rooms_quick():
    rate, med = _twin_rate(range(40), **KW)
    assert rate >= 0.95 and med <= 0.03
    assert _twin_false(range(20), door=False) == 0
    assert _twin_false(range(20), door_width=0.5) == 0


@pytest.mark.slow
def test_twin_rooms_200():
    """Issue 4: ≥ 98 % detected with median midpoint error ≤ 3 cm on 200 random rooms;
    no detection in 200 rooms without a door nor in 200 with only a 0.5 m gap."""
    rate, med = _twin_rate(range(200), **KW)
    assert rate >= 0.98, rate
    assert med <= 0.03, med
    assert _twin_false(range(1000, 1200), door=False) == 0
    assert _twin_false(range(2000, 2200), door_width=0.5) == 0


# ---------------------------------------------------------------- look-alikes (issue 14)
# The twin's room (interior [0, 4] × [0, 5], the door wall at y = 5, START looks along +y
# from (2, 1.5)): each look-alike below was a doorway to the detector before issue 14.


def _doors(walls, pose=START, seed=11, n=10, dropout=0.0):
    """The doorways of ``n`` noisy scans of ``walls`` from ``pose`` (a list per scan)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        sc = cast(walls, pose, mount=MOUNT, rng=rng, dropout=dropout)
        out.append(detect_all(sc, extract(sc)))
    return out


def test_gap_between_two_cabinets_is_not_a_door():
    """Two cabinets 0.5 m deep against the closed far wall, 0.9 m apart: their fronts are
    one line with a door-wide gap, but the wall closes it 0.5 m behind (free space
    behind the opening)."""
    cabinets = np.concatenate((box(0.3, 4.5, 1.55, 5.0), box(2.45, 4.5, 3.7, 5.0)))
    walls = np.concatenate((wall_room(None), cabinets))
    for pose in (START, np.array([1.0, 1.5, np.radians(70)]), np.array([3.0, 2.0, 2.0])):
        assert all(d == [] for d in _doors(walls, pose)), pose


def test_niche_is_not_a_door():
    """A door-wide niche, 0.3 m deep, in a thick far wall."""
    t = 0.4
    walls = np.concatenate((wall_room((1.5, 2.4), t=t), box(1.5, 5.3, 2.4, 5.0 + t)))
    assert all(d == [] for d in _doors(walls))


def test_box_in_front_of_a_wall_is_not_a_door():
    """A box standing 0.6 m in front of the closed far wall, 0.9 m from the side wall:
    the box's face and the wall are not one wall line, and the box's face, extended to
    the side wall, is the face of something standing in the room (its far end free)."""
    walls = np.concatenate((wall_room(None), box(0.9, 3.6, 2.2, 4.4)))
    for pose in (START, np.array([2.8, 1.0, np.radians(100)])):
        assert all(d == [] for d in _doors(walls, pose)), pose


def test_bed_a_door_width_from_a_wall_is_not_a_door():
    """A bed (2 × 0.9 m) parallel to the left wall, 0.9 m from it, its foot towards the
    chair: the foot, extended to the wall, looks like a doorway abutting it (Fig. 3a)."""
    walls = np.concatenate((wall_room(None), box(0.9, 2.8, 1.8, 4.8)))
    assert all(d == [] for d in _doors(walls, np.array([2.5, 1.0, np.radians(100)])))


def test_door_flush_with_a_side_wall_with_a_box_beside_it():
    """The real thing next to a look-alike: a door flush with the left wall, a box in
    the room to its right; the door is found, the box makes none."""
    walls = np.concatenate((wall_room((0.0, 0.9)), box(2.2, 3.4, 3.0, 4.0)))
    for doors in _doors(walls):
        assert [d.disposition for d in doors] == ["left"]
        assert abs(doors[0].width - 0.9) < 0.1


@pytest.mark.parametrize("t", [0.1, 0.35])
@pytest.mark.parametrize("dropout", [0.0, 0.1])
def test_thick_walls_at_an_angle_with_dropouts(t, dropout):
    """Doors in 0.1 m and 0.35 m walls (their reveals in view) seen 40° off their normal,
    with 0 % and 10 % dropouts: found in at least 9 of 10 scans, never twice."""
    walls = wall_room((1.5, 2.4), t=t)
    pose = np.array([0.4, 2.4, np.radians(55)])
    doors = _doors(walls, pose, dropout=dropout)
    assert sum(len(d) == 1 for d in doors) >= 9 and all(len(d) <= 1 for d in doors)
    truth = to_chair(pose, np.array([[1.95, 5.0]]))[0]
    assert all(np.linalg.norm(d[0].midpoint - truth) < 0.06 for d in doors if d)


def test_dropout_next_to_a_jamb_does_not_hide_it():
    """Dropouts on the beams just past a wall's end are skipped: the jamb is still one."""
    walls = wall_room((1.5, 2.4))
    sc = cast(walls, START, mount=MOUNT, rng=np.random.default_rng(12))
    f = extract(sc)
    d0 = detect(sc, f)
    assert d0 is not None
    # the beams on both sides of each jamb's bearing
    r = sc.ranges.copy()
    for jamb in d0.jambs:
        k = int(np.searchsorted(sc.angles, np.arctan2(*(jamb - sc.mount)[::-1])))
        r[[k - 1, k]] = np.nan
    sc2 = Scan(sc.t, r, sc.angles, sc.max_range, sc.mount)
    d = detect(sc2, extract(sc2))
    assert d is not None and np.linalg.norm(d.midpoint - d0.midpoint) < 0.05
