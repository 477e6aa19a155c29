"""Orchard geometry from canopy centroids: the planting lattice of any planting."""
import numpy as np
import pytest

from canopy_mcl.perception.geometry import GeometryError, find_rows, hedgerow_basis


def planting(rows, trees, row_spacing, tree_spacing, angle_deg=0.0, offset=False, missing=0.0,
             strays=0, jitter=0.15, seed=1):
    """Centroids of a block: rows along angle_deg, every other row shifted half a spacing when
    offset; a fraction of trees missing, a few strays anywhere, each centroid jittered."""
    rng = np.random.default_rng(seed)
    a = np.radians(angle_deg)
    u, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    pts = []
    for r in range(rows):
        for c in range(trees):
            if rng.random() < missing:
                continue
            along = (c + (0.5 if offset and r % 2 else 0.0)) * tree_spacing
            pts.append(100 + along * u + r * row_spacing * n + rng.normal(0, jitter, 2))
    pts = np.array(pts)
    if strays:
        lo, hi = pts.min(0), pts.max(0)
        pts = np.vstack([pts, lo + rng.random((strays, 2)) * (hi - lo)])
    return pts


def angle_of(g):
    return np.degrees(np.arctan2(g.direction[1], g.direction[0]))


@pytest.mark.parametrize("angle", [0.0, 17.0, -40.0, 75.0])
def test_rectangular_blocks_at_any_angle(angle):
    g = find_rows(planting(8, 12, 7.1, 5.9, angle))
    assert (g.rows, g.columns) == (8, 12)
    assert abs((angle_of(g) - angle + 90) % 180 - 90) < 1.0
    assert g.row_spacing == pytest.approx(7.1, rel=0.03) and g.tree_spacing == pytest.approx(5.9, rel=0.03)
    assert not g.offset_rows
    assert len(g.trees) == 96


def test_missing_trees_and_strays_keep_the_lattice():
    g = find_rows(planting(10, 15, 7.0, 5.0, 12.0, missing=0.15, strays=6))
    assert (g.rows, g.columns) == (10, 15)
    assert g.tree_spacing == pytest.approx(5.0, rel=0.03)


def test_offset_rows_are_a_quincunx():
    g = find_rows(planting(9, 14, 6.0, 7.0, 25.0, offset=True))
    assert g.rows == 9 and g.offset_rows
    assert g.tree_spacing == pytest.approx(7.0, rel=0.03) and g.row_spacing == pytest.approx(6.0, rel=0.03)
    shifts = np.abs(g.row_shift)
    assert set(np.round(shifts, 2)) == {0.0, 0.5}
    assert np.all(shifts[1:] != shifts[:-1]), "every other row"
    # a tree of an offset row sits at its lattice point
    t = next(t for t in g.trees if t["row"] == 2)
    assert np.hypot(*(g.point(t["row"], t["column"]) - (t["x"], t["y"]))) < 0.6


def test_a_square_grid_picks_its_rows_deterministically():
    # 6 lines of 20 trees one way, 20 lines of 6 the other: rows along the long side
    pts = planting(6, 20, 7.0, 7.0, 30.0)
    g = find_rows(pts)
    assert (g.rows, g.columns) == (6, 20) and abs(angle_of(g) - 30.0) < 1.0
    assert "square grid" in g.note
    assert find_rows(pts[::-1]).note == g.note, "the same choice whatever the order of the canopies"


def test_a_thin_strip_of_two_rows():
    g = find_rows(planting(2, 25, 6.5, 4.0, -10.0))
    assert (g.rows, g.columns) == (2, 25)


def test_a_hedgerow_is_rows_of_crown_pieces():
    # crowns merge along the row: the extraction cuts each row into crown-sized pieces 2.4 m apart
    g = find_rows(planting(7, 30, 4.0, 2.4, 5.0, jitter=0.3))
    assert g.rows == 7 and g.row_spacing == pytest.approx(4.0, rel=0.05)


def test_hedges_cut_into_pieces_at_irregular_places_lie_on_lines():
    # each hedge's pieces 2.5-5.5 m apart at random, rows 5.5 m apart: the lines' basis (the
    # fallback of find_rows where no lattice of trees fits, test_run_experiment's hedgerow)
    rng = np.random.default_rng(7)
    a = np.radians(-20.0)
    u, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    pts = np.array([along * u + r * 5.5 * n + rng.normal(0, 0.2, 2)
                    for r in range(6) for along in np.cumsum(rng.uniform(2.5, 5.5, 12))])
    along, across = hedgerow_basis(pts)
    assert abs(np.degrees(np.arctan2(along[1], along[0])) % 180 - 160.0) < 1.0
    assert np.linalg.norm(across) == pytest.approx(5.5, rel=0.03)
    assert 2.5 < np.linalg.norm(along) < 5.5
    assert hedgerow_basis(rng.random((150, 2)) * 80) is None, "an irregular grove has no lines"


def test_an_irregular_grove_is_refused_with_the_reason():
    rng = np.random.default_rng(4)
    with pytest.raises(GeometryError, match="no planting lattice"):
        find_rows(rng.random((150, 2)) * 80)
    with pytest.raises(GeometryError, match="too few"):
        find_rows(planting(1, 4, 7.0, 5.0))


def test_a_few_trees_at_random_are_not_taken_for_hedges():
    # Few points lie near some set of parallel lines by chance (11 at random: the best of the
    # waves tried reaches a concentration of 0.76 in the median of 30 draws): the lines must beat
    # what chance reaches with that many points. Points truly on lines still pass.
    rng = np.random.default_rng(0)
    taken = sum(hedgerow_basis(rng.random((n, 2)) * 40) is not None for n in (8, 11, 16, 25) for _ in range(10))
    assert taken == 0, f"{taken} of 40 random groves taken for hedges"
    a = np.radians(15.0)
    u, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    pts = np.array([t * u + r * 6.0 * n + rng.normal(0, 0.15, 2)
                    for r in range(3) for t in np.cumsum(rng.uniform(2.5, 5.5, 5))])
    assert hedgerow_basis(pts) is not None, "15 pieces on three lines are hedges"


def test_a_geometry_written_as_json_reads_back_the_same_and_a_bad_one_is_named():
    import json
    from canopy_mcl.perception.geometry import OrchardGeometry
    g = find_rows(planting(9, 14, 6.0, 7.0, 25.0, offset=True))
    back = OrchardGeometry.from_dict(json.loads(json.dumps(g.to_dict())))
    for row, column in ((1, 1), (2.5, 3), (9, 14), (0, 15)):   # trees, aisles, headlands
        assert np.allclose(back.point(row, column), g.point(row, column))
        assert back.label(row, column) == g.label(row, column)
    assert back.trees == g.trees and back.offset_rows and back.note == g.note
    bad = dict(g.to_dict(), row_spacing="os.system")
    with pytest.raises(GeometryError, match="'row_spacing' is not a positive number"):
        OrchardGeometry.from_dict(bad)
    with pytest.raises(GeometryError, match="'row_shift' is not a list of 9 finite numbers"):
        OrchardGeometry.from_dict(dict(g.to_dict(), row_shift=[0.0]))
