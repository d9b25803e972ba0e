"""Outlines of any simple polygon: faces, contact ranges from the geometry, refusals."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from flatpush.errors import InvalidInputError
from flatpush.outline import Outline, outline_from_parts
from flatpush.polygon import ConvexPolygon
from flatpush.scenario import SliderSpec

BAR = [(-60, 0), (60, 0), (60, 30), (-60, 30)]
STEM = [(-15, 30), (15, 30), (15, 120), (-15, 120)]
R = 15.0


def _tee() -> Outline:
    return outline_from_parts([BAR, STEM], center=(0, 45))


def _disk_touches(outline: Outline, face, c: float) -> tuple[float, float]:
    """(distance to the pushed edge, distance to the rest of the outline) of the disk's centre."""
    centre = outline.center + face.pusher_centre(c, R)
    a, b = outline.edge(face.index)
    edge = LineString([a, b])
    others = [LineString(outline.edge(j)) for j in range(outline.n_faces) if j != face.index]
    p = Point(centre)
    return edge.distance(p), min(o.distance(p) for o in others)


def test_the_tee_is_one_outline_of_eight_edges_with_every_edge_a_face() -> None:
    tee = _tee()
    assert tee.n_faces == 8
    assert Polygon(tee.vertices).area == pytest.approx(120 * 30 + 30 * 90)
    assert len(tee.contact_faces(R)) == 8


@pytest.mark.parametrize("k", range(8))
def test_over_each_face_s_range_the_disk_touches_that_edge_and_nothing_else(k: int) -> None:
    tee = _tee()
    face = next(f for f in tee.contact_faces(R) if f.index == k)
    polygon = tee.polygon
    for c in np.linspace(face.c_min, face.c_max, 25):
        on_edge, rest = _disk_touches(tee, face, c)
        assert on_edge == pytest.approx(R, abs=1e-9)
        assert rest >= R - 1e-6
        assert not polygon.contains(Point(tee.center + face.pusher_centre(c, R)))


def test_under_the_bar_beside_the_stem_the_range_stops_a_radius_short_of_the_stem() -> None:
    tee = _tee()
    for face in tee.contact_faces(R):
        a, b = tee.edge(face.index)
        if not (a[1] == b[1] == 30):  # the bar's top, on either side of the stem
            continue
        # the range ends where the disk's centre is a radius from the stem's side (x = +-15)
        ends = [tee.center + face.contact_point(c) for c in (face.c_min, face.c_max)]
        inner = min(ends, key=lambda p: abs(p[0]))
        assert abs(inner[0]) == pytest.approx(15 + R)
        # and just past it the disk cuts into the stem
        past = (
            face.c_min - 0.5
            if abs((tee.center + face.contact_point(face.c_min))[0]) < 40
            else face.c_max + 0.5
        )
        _, rest = _disk_touches(tee, face, past)
        assert rest < R - 0.4


def test_the_stem_s_sides_start_a_radius_above_the_bar() -> None:
    tee = _tee()
    for face in tee.contact_faces(R):
        a, b = tee.edge(face.index)
        if a[0] == b[0] and abs(a[0]) == 15:
            ys = sorted((tee.center + face.contact_point(c))[1] for c in (face.c_min, face.c_max))
            assert ys == pytest.approx([30 + R, 120])


def test_a_convex_polygon_gets_the_faces_of_convex_polygon() -> None:
    square = ConvexPolygon.rectangle(0.1, 0.06)
    outline = Outline(square.vertices)
    for face in outline.contact_faces(0.01):
        ref = square.face(face.index)
        assert face.distance == pytest.approx(ref.distance)
        assert (face.c_min, face.c_max) == pytest.approx((ref.c_min, ref.c_max))
        assert face.psi == pytest.approx(ref.psi)


def test_the_centre_may_lie_beyond_a_face_s_line() -> None:
    faces = {f.index: f for f in _tee().contact_faces(R)}
    # the bar's top beside the stem lies 15 px below the centre of gravity (0, 45)
    assert sorted(f.distance for f in faces.values())[:2] == pytest.approx([-15.0, -15.0])


@pytest.mark.parametrize(
    ("vertices", "words"),
    [
        ([(0, 0), (2, 2), (2, 0), (0, 2)], "intersects itself"),
        ([(0, 0), (0, 1), (1, 1), (1, 0)], "counter-clockwise"),
        ([(0, 0), (1, 0), (2, 0), (1, 1)], "straight line"),
        ([(0, 0), (1, 0), (1, 0), (0, 1)], "coincide"),
        ([(0, 0), (1, 0)], "at least 3"),
    ],
)
def test_bad_outlines_are_refused_naming_the_problem(vertices, words: str) -> None:
    with pytest.raises(InvalidInputError, match=words) as info:
        Outline(vertices)
    assert str(info.value).startswith("slider.polygon:")


def test_parts_that_do_not_join_and_a_centre_outside_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="one polygon"):
        outline_from_parts([BAR, [(100, 100), (110, 100), (110, 110)]])
    with pytest.raises(InvalidInputError, match=r"slider\.center: expected a point inside the outline"):
        parts = tuple(tuple((float(x), float(y)) for x, y in p) for p in (BAR, STEM))
        SliderSpec(1.0, 1.0, 54.77, parts=parts, center=(50.0, 100.0))


def test_beta_of_an_outline_against_closed_forms() -> None:
    """The signed fan's quadrature: a convex polygon's closed forms, and the T's radius of
    gyration from its two rectangles (parallel axes)."""
    pentagon = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 6)[:-1] - np.pi / 2])
    convex = ConvexPolygon(pentagon)
    shape = Outline(pentagon)
    assert shape.beta("uniform")[0] == pytest.approx(convex.beta_uniform(), rel=1e-12)
    assert shape.beta("limit_surface")[0] == pytest.approx(convex.beta_limit_surface(), rel=1e-9)
    tee = outline_from_parts([BAR, STEM])
    centred = Outline(tee.vertices - tee.center, center=np.zeros(2))
    polar, area = 0.0, 0.0
    for (x0, y0), (x1, y1) in (((-60, 0), (60, 30)), ((-15, 30), (15, 120))):
        a, b = x1 - x0, y1 - y0
        d2 = (0.5 * (x0 + x1) - tee.center[0]) ** 2 + (0.5 * (y0 + y1) - tee.center[1]) ** 2
        polar += a * b * ((a * a + b * b) / 12.0 + d2)
        area += a * b
    assert centred.beta("uniform")[0] == pytest.approx(np.sqrt(polar / area), rel=1e-12)
    with pytest.raises(InvalidInputError, match=r"slider\.beta: expected a number where slider\.center"):
        Outline(tee.vertices, center=(0.0, 45.0)).beta("uniform")
