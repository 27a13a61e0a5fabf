"""The structure against the SPEC's counts and numbering, typed again here."""
import numpy as np
import pytest

from trussnb.model.structure import BAY_HEIGHT, BAY_LENGTH, BAY_WIDTH, build_truss


@pytest.fixture(scope="module")
def truss():
    return build_truss()


def test_counts(truss):
    assert truss.n_nodes == 56
    assert len(truss.members) == 160
    kinds = {}
    for m in truss.members:
        kinds[m.kind] = kinds.get(m.kind, 0) + 1
    assert kinds == {"bottom_chord": 28, "top_chord": 24, "vertical": 26, "end_post": 4,
                     "diagonal": 24, "bottom_transverse": 15, "top_transverse": 13,
                     "bottom_bracing": 14, "top_bracing": 12}
    pairs = {tuple(sorted((m.i, m.j))) for m in truss.members}
    assert len(pairs) == 160  # no duplicate member


def test_captured_indices_and_sensors(truss):
    by_index = {m.index: m for m in truss.members if m.index}
    assert sorted(by_index) == list(range(1, 30))
    x = lambda n: truss.xyz[n - 1]  # noqa: E731
    for k in range(1, 8):   # bottom chords of bays 3..9
        m = by_index[k]
        assert m.kind == "bottom_chord" and m.station == k + 2 and m.plane == "near"
    for k in range(8, 15):  # top chords of bays 3..9
        assert by_index[k].kind == "top_chord" and by_index[k].station == k - 5
    for k in range(15, 23):  # verticals at s = 3..10
        m = by_index[k]
        assert m.kind == "vertical"
        assert x(m.i)[0] == pytest.approx((k - 12) * BAY_LENGTH)
    for k in range(23, 30):  # diagonals of bays 3..9, sloping down toward mid-span
        m = by_index[k]
        s = k - 20
        ends = sorted([x(m.i), x(m.j)], key=lambda p: p[0])
        assert ends[0][0] == pytest.approx(s * BAY_LENGTH)
        low_end_x = ends[0][0] if ends[0][2] < ends[1][2] else ends[1][0]
        # the bottom end is the one nearer mid-span (x = 7 bays)
        assert abs(low_end_x - 7 * BAY_LENGTH) < abs(
            (ends[0][0] + ends[1][0] - low_end_x) - 7 * BAY_LENGTH) + 1e-12
    sensors = truss.sensor_nodes
    assert len(sensors) == 16
    np.testing.assert_allclose(truss.xyz[sensors[:8] - 1][:, 0], np.arange(3, 11) * BAY_LENGTH)
    np.testing.assert_allclose(truss.xyz[sensors - 1][:, 1], 0.0)
    np.testing.assert_allclose(truss.xyz[sensors[8:] - 1][:, 2], BAY_HEIGHT)


def test_scale_factors_move_geometry():
    nominal, built = build_truss(), build_truss((0.998, 0.96, 1.03))
    np.testing.assert_allclose(built.xyz, nominal.xyz * [0.998, 0.96, 1.03])
    assert nominal.xyz[:, 1].max() == pytest.approx(BAY_WIDTH)
    with pytest.raises(ValueError):
        build_truss((1.0, 0.0, 1.0))
