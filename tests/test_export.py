"""tcpa.export's Abaqus / CalculiX deck, read as text (CalculiX itself runs in test_calculix.py):
nodes, elements and their sets, the clamp, the rigid end with its reference and rotation nodes,
the orientation distribution, the fiber's engineering constants and expansion tables, the core,
the two steps with the config's load and temperatures, and what check_exportable refuses."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from tcpa.config import ConfigError, config_from_dict
from tcpa.export import check_exportable, secant_coefficient, write_inp
from tcpa.fem.model import build_model

T0, T_END = 21.0, 40.0
LOAD = 0.25

COIL = {"geometry": {"turns": 0.5},
        "twist": {"partitions": 2},
        "mesh": {"around": 8, "per_turn": 8, "orientation": "element", "integration": "full"},
        "material": {"thermal_strain": "secant"},
        "loading": {"T0": T0, "T_end": T_END, "load": LOAD, "temperature_step": 4.0,
                    "load_increments": 2}}


def _merge(base, **over):
    doc = {k: dict(v) for k, v in base.items()}
    for section, values in over.items():
        doc.setdefault(section, {}).update(values)
    return doc


class Deck:
    """The deck's keyword cards, each with its data lines."""

    def __init__(self, text: str):
        self.text = text
        self.cards: list[tuple[str, list[str]]] = []
        for line in text.splitlines():
            if line.startswith("*"):
                self.cards.append((line, []))
            else:
                assert self.cards, line
                self.cards[-1][1].append(line)

    def find(self, keyword: str) -> list[tuple[str, list[str]]]:
        """Cards whose keyword line starts with keyword (case as written)."""
        return [c for c in self.cards if c[0].split(",")[0].strip() == keyword]

    def one(self, head: str) -> list[str]:
        """The data lines of the one card whose full keyword line is head."""
        found = [d for h, d in self.cards if h == head]
        assert len(found) == 1, (head, len(found))
        return found[0]

    def keywords(self) -> list[str]:
        return [h.split(",")[0] for h, _ in self.cards]


def _ints(lines):
    return [int(v) for line in lines for v in line.split(",") if v.strip()]


def _numbers(line):
    return [float(v) for v in line.split(",")]


def _elements(lines):
    """{id: node ids} from *ELEMENT data lines (a trailing comma continues the element)."""
    out, cur = {}, []
    for line in lines:
        cur += [int(v) for v in line.split(",") if v.strip()]
        if not line.rstrip().endswith(","):
            out[cur[0]] = cur[1:]
            cur = []
    assert not cur
    return out


@pytest.fixture(scope="module")
def coil(tmp_path_factory):
    model = build_model(config_from_dict(COIL))
    path = write_inp(model, tmp_path_factory.mktemp("deck") / "coil.inp")
    return model, Deck(path.read_text())


@pytest.fixture(scope="module")
def cored(tmp_path_factory):
    """With a core and the guided end: the CORE material and the held reference DOFs."""
    doc = _merge(COIL, core={"radius": 0.2, "E": 1234.5, "nu": 0.31, "alpha": 4.5e-5},
                 loading={"end": "guided"})
    model = build_model(config_from_dict(doc))
    path = write_inp(model, tmp_path_factory.mktemp("deck") / "cored.inp")
    return model, Deck(path.read_text())


@pytest.fixture(scope="module")
def fiber(tmp_path_factory):
    doc = {"model": {"kind": "fiber"}, "fiber": {"layers": 3, "end_rotation": "fixed", "length": 2.0},
           "twist": {"partitions": 2, "surface_angle": 40.0},
           "mesh": {"around": 8, "orientation": "element", "integration": "reduced"},
           "loading": {"T0": T0, "T_end": T_END, "load": LOAD, "load_increments": 1}}
    model = build_model(config_from_dict(doc))
    path = write_inp(model, tmp_path_factory.mktemp("deck") / "fiber.inp")
    return model, Deck(path.read_text())


def test_write_inp_returns_the_path(tmp_path):
    model = build_model(config_from_dict(COIL))
    target = tmp_path / "sub.inp"
    out = write_inp(model, str(target))
    assert out == target and target.read_text().startswith("*HEADING\n")
    assert target.read_text().endswith("*END STEP\n")


def test_card_order(coil):
    _, deck = coil
    kw = deck.keywords()
    assert kw[0] == "*HEADING"
    assert deck.one("*HEADING") == ["tcpa coil: exported model (units mm, N, MPa, degC)"]
    # model data before the steps; nodes before elements; materials before the sections
    first_step = kw.index("*STEP")
    for k in ("*NODE", "*ELEMENT", "*ELSET", "*NSET", "*ORIENTATION", "*MATERIAL", "*SOLID SECTION",
              "*RIGID BODY", "*BOUNDARY", "*INITIAL CONDITIONS"):
        assert k in kw[:first_step], k
        assert k not in kw[first_step:], k
    assert kw.index("*NODE") < kw.index("*ELEMENT")
    assert kw.index("*DISTRIBUTION") < kw.index("*ORIENTATION") < kw.index("*SOLID SECTION")
    assert kw.index("*MATERIAL") < kw.index("*SOLID SECTION")
    assert kw.count("*STEP") == kw.count("*END STEP") == 2


def test_nodes_equal_the_mesh(coil):
    model, deck = coil
    lines = deck.one("*NODE, NSET=NALL")
    nodes = model.mesh.nodes
    assert len(lines) == len(nodes)
    ids = [int(line.split(",")[0]) for line in lines]
    assert ids == list(range(1, len(nodes) + 1))  # tcpa's node i is the deck's node i + 1
    X = np.array([_numbers(line)[1:] for line in lines])
    assert X.shape == nodes.shape
    np.testing.assert_allclose(X, nodes, rtol=1e-11, atol=1e-12)


def test_reference_and_rotation_nodes(coil):
    model, deck = coil
    nn = len(model.mesh.nodes)
    (ref,) = deck.one("*NODE, NSET=NREF")
    (rot,) = deck.one("*NODE, NSET=NROT")
    assert int(ref.split(",")[0]) == nn + 1 and int(rot.split(",")[0]) == nn + 2
    # the coil's reference point: the centerline's bottom end c(0) = (R, 0, 0)
    R = model.config.geometry.coil_radius
    np.testing.assert_allclose(_numbers(ref)[1:], [R, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(_numbers(rot)[1:], model.reference_point, atol=1e-12)
    assert deck.one("*RIGID BODY, NSET=RIGID, REF NODE={}, ROT NODE={}".format(nn + 1, nn + 2)) == []


def test_element_blocks_types_counts_and_connectivity(coil):
    model, deck = coil
    cards = deck.find("*ELEMENT")
    heads = [h for h, _ in cards]
    assert heads == ["*ELEMENT, TYPE=C3D15, ELSET=EWEDGE15", "*ELEMENT, TYPE=C3D20, ELSET=EHEXAHEDRON20"]
    assert [b.kind for b in model.mesh.blocks] == ["wedge15", "hexahedron20"]
    next_id = 1
    for (_, lines), block in zip(cards, model.mesh.blocks):
        els = _elements(lines)
        conn = block.connectivity
        assert len(els) == len(conn) > 0
        assert list(els) == list(range(next_id, next_id + len(conn)))  # consecutive over the blocks
        next_id += len(conn)
        np.testing.assert_array_equal(np.array(list(els.values())), conn + 1)
        # Abaqus: at most 16 entries on a data line
        assert max(len(line.rstrip(",").split(",")) for line in lines) <= 16
    assert next_id - 1 == model.mesh.n_elements


def _near_midpoint(X, a, b, m):
    """Node m lies near the midpoint of the edge a–b (the mesh is curved, so not exactly)."""
    edge = np.linalg.norm(X[a] - X[b])
    return np.linalg.norm(X[m] - 0.5 * (X[a] + X[b])) < 0.2 * edge


# Abaqus' mid-edge node order: C3D20 nodes 9-20, C3D15 nodes 7-15 (1-based corner pairs)
C3D20_EDGES = [(1, 2), (2, 3), (3, 4), (4, 1), (5, 6), (6, 7), (7, 8), (8, 5), (1, 5), (2, 6), (3, 7), (4, 8)]
C3D15_EDGES = [(1, 2), (2, 3), (3, 1), (4, 5), (5, 6), (6, 4), (1, 4), (2, 5), (3, 6)]


def test_mid_edge_nodes_in_abaqus_order(coil):
    model, deck = coil
    X = np.vstack([[np.nan] * 3, model.mesh.nodes])  # 1-based
    for (head, lines), edges, ncorner in ((deck.find("*ELEMENT")[0], C3D15_EDGES, 6),
                                          (deck.find("*ELEMENT")[1], C3D20_EDGES, 8)):
        for nodes in _elements(lines).values():
            assert len(nodes) == ncorner + len(edges), head
            for k, (a, b) in enumerate(edges):
                assert _near_midpoint(X, nodes[a - 1], nodes[b - 1], nodes[ncorner + k]), (head, k)
    # and the hexahedra have positive volume in the deck's corner order (1-2-3-4 counterclockwise
    # seen from 5-6-7-8's side)
    for nodes in _elements(deck.find("*ELEMENT")[1][1]).values():
        c = X[nodes[:8]]
        assert np.dot(np.cross(c[1] - c[0], c[3] - c[0]), c[4] - c[0]) > 0


def test_element_sets(coil):
    model, deck = coil
    n = model.config.twist.partitions
    ids_by_block = []
    start = 1
    for b in model.mesh.blocks:
        ids_by_block.append(np.arange(start, start + len(b.connectivity)))
        start += len(b.connectivity)
    for k in range(1, n + 1):
        expect = np.concatenate([ids[(b.annulus == k) & ~b.core] for ids, b in zip(ids_by_block, model.mesh.blocks)])
        lines = deck.one(f"*ELSET, ELSET=ANNULUS_{k}")
        assert sorted(_ints(lines)) == expect.tolist() and len(expect) > 0
        assert max(len(line.split(",")) for line in lines) <= 16
    assert deck.find("*ELSET") and all("CORE" not in h for h, _ in deck.cards)  # no core here
    assert deck.one("*ELSET, ELSET=FIBER") == [", ".join(f"ANNULUS_{k}" for k in range(1, n + 1))]
    # every element in exactly one annulus set
    all_ids = sorted(i for k in range(1, n + 1) for i in _ints(deck.one(f"*ELSET, ELSET=ANNULUS_{k}")))
    assert all_ids == list(range(1, model.mesh.n_elements + 1))


def test_clamped_top_and_rigid_bottom(coil):
    model, deck = coil
    clamped = np.array(_ints(deck.one("*NSET, NSET=CLAMPED"))) - 1
    rigid = np.array(_ints(deck.one("*NSET, NSET=RIGID"))) - 1
    np.testing.assert_array_equal(clamped, model.mesh.node_groups["top"])
    np.testing.assert_array_equal(rigid, model.mesh.node_groups["bottom"])
    X = model.mesh.nodes
    # the end faces are the normal sections at θ = 0 (bottom, rigid) and θ = 2πN (top, clamped)
    theta = model.mesh.node_param
    np.testing.assert_allclose(theta[rigid], 0.0, atol=1e-12)
    np.testing.assert_allclose(theta[clamped], model.centerline.param_end, rtol=1e-12)
    assert len(rigid) == len(clamped) == np.sum(np.abs(theta) < 1e-12)
    assert X[rigid, 2].mean() == pytest.approx(0.0, abs=1e-9)
    assert X[clamped, 2].mean() == pytest.approx(model.config.geometry.length, rel=1e-9)
    assert not set(clamped) & set(rigid)
    bc = deck.one("*BOUNDARY")
    assert bc[0] == "CLAMPED, 1, 3"
    nn = len(X)
    # end = 'paper': only the rotation about z held (the rotation node's 3rd DOF)
    assert bc[1:] == [f"{nn + 2}, 3, 3"]


def test_guided_end_holds_all_but_uz(cored):
    model, deck = cored
    nn = len(model.mesh.nodes)
    ref, rot = nn + 1, nn + 2
    assert deck.one("*BOUNDARY") == ["CLAMPED, 1, 3", f"{ref}, 1, 1", f"{ref}, 2, 2",
                                     f"{rot}, 1, 1", f"{rot}, 2, 2", f"{rot}, 3, 3"]


def _frame_rows(deck):
    lines = deck.one("*DISTRIBUTION, NAME=FRAMES")
    assert lines[0] == ", 1., 0., 0., 0., 1., 0."  # the default (for elements not listed)
    return {int(line.split(",")[0]): np.array(_numbers(line)[1:]) for line in lines[1:]}


def test_orientation_distribution(coil):
    model, deck = coil
    rows = _frame_rows(deck)
    assert sorted(rows) == list(range(1, model.mesh.n_elements + 1))  # every (fiber) element
    assert deck.one("*ORIENTATION, NAME=TWIST, SYSTEM=RECTANGULAR") == ["FRAMES"]
    eid = 0
    for b, fr in zip(model.blocks, model.frames):
        ne, nq = b.shape
        Q = fr.Q.reshape(ne, nq, 3, 3)[:, 0]  # orientation = 'element': one frame per element
        for e in range(ne):
            eid += 1
            a, c = rows[eid][:3], rows[eid][3:]
            np.testing.assert_allclose(a, Q[e, :, 0], atol=1e-9)  # material axis 1
            np.testing.assert_allclose(c, Q[e, :, 1], atol=1e-9)  # material axis 2
            assert abs(a @ c) < 1e-9 and abs(np.linalg.norm(a) - 1) < 1e-9
    # the twisted fiber axis is not the centerline tangent: axis 1 leans by about α (non-trivial)
    assert len({tuple(np.round(r, 6)) for r in rows.values()}) == len(rows)


def test_fiber_material_engineering_constants(coil):
    model, deck = coil
    assert deck.one("*MATERIAL, NAME=FIBER") == []
    lines = deck.one("*ELASTIC, TYPE=ENGINEERING CONSTANTS")
    assert len(lines) % 2 == 0
    temps = []
    for first, second in zip(lines[::2], lines[1::2]):
        v = _numbers(first) + _numbers(second)
        assert len(_numbers(first)) == 8 and len(v) == 10
        T = v[9]
        temps.append(T)
        S = model.fiber.compliance(T)  # Voigt (11, 22, 33, 23, 13, 12)
        E1, E2, E3, n12, n13, n23, G12, G13, G23 = v[:9]
        np.testing.assert_allclose([E1, E2, E3], 1 / np.diag(S)[:3], rtol=1e-9)
        np.testing.assert_allclose([n12, n13, n23], [-S[0, 1] * E1, -S[0, 2] * E1, -S[1, 2] * E2], rtol=1e-9)
        np.testing.assert_allclose([G12, G13, G23], [1 / S[5, 5], 1 / S[4, 4], 1 / S[3, 3]], rtol=1e-9)
        # transversely isotropic about axis 1: G23 = E2 / (2 (1 + ν23)), E1 ≠ E2
        assert G23 == pytest.approx(E2 / (2 * (1 + n23)), rel=1e-8)
        assert abs(E1 / E2 - 1) > 0.1
    # the table spans T0 → T_end every 2 °C, ends included
    assert temps == pytest.approx(list(np.arange(T0, T_END, 2.0)) + [T_END])
    assert len(temps) == math.ceil((T_END - T0) / 2.0) + 1


def test_fiber_expansion_table_is_secant_to_tcpa(coil):
    model, deck = coil
    lines = deck.one(f"*EXPANSION, TYPE=ORTHO, ZERO={T0:g}")
    cfg = model.config
    rows = np.array([_numbers(line) for line in lines])
    assert rows.shape[1] == 4
    assert rows[:, 3] == pytest.approx(list(np.arange(T0, T_END, 2.0)) + [T_END])
    for a1, a2, a3, T in rows:
        np.testing.assert_allclose([a1, a2, a3], secant_coefficient(model.fiber, T, T0, "secant", T0),
                                   rtol=1e-10)
        if T != T0:  # α_s (T - T0) is tcpa's thermal strain
            eps = model.fiber.thermal_strains(T, T0, cfg.material.thermal_strain, T0)
            np.testing.assert_allclose(np.array([a1, a2, a3]) * (T - T0), eps, rtol=1e-10, atol=1e-15)
    # nylon: contracts along the fiber, expands across it
    assert np.all(rows[:, 0] < 0) and np.all(rows[:, 1] > 0)
    np.testing.assert_allclose(rows[:, 1], rows[:, 2])
    assert deck.one("*SOLID SECTION, ELSET=FIBER, MATERIAL=FIBER, ORIENTATION=TWIST") == []


def test_secant_coefficient_at_T0_is_the_tangent():
    model = build_model(config_from_dict(COIL))
    fib = model.fiber
    a0 = secant_coefficient(fib, T0, T0, "secant", T0)
    h = 1e-4
    slope = fib.thermal_strains(T0 + h, T0, "secant", T0) / h
    np.testing.assert_allclose(a0, slope, rtol=1e-3)
    assert np.all(np.isfinite(a0))


def test_core_material_and_section(cored):
    model, deck = cored
    b_core = [b.core for b in model.mesh.blocks]
    assert any(c.any() for c in b_core)
    ids, start = [], 1
    for c in b_core:
        ids += (start + np.flatnonzero(c)).tolist()
        start += len(c)
    assert sorted(_ints(deck.one("*ELSET, ELSET=CORE"))) == ids
    # the core's elements get no frame row (isotropic, no orientation) and are not in FIBER
    assert not set(ids) & set(_frame_rows(deck))
    assert "CORE" not in deck.one("*ELSET, ELSET=FIBER")[0]
    i = [h for h, _ in deck.cards].index("*MATERIAL, NAME=CORE")
    (h1, d1), (h2, d2), (h3, d3) = deck.cards[i + 1:i + 4]
    assert h1 == "*ELASTIC" and _numbers(d1[0]) == pytest.approx([1234.5, 0.31])
    assert h2 == f"*EXPANSION, ZERO={T0:g}" and _numbers(d2[0]) == pytest.approx([4.5e-5])
    assert h3 == "*SOLID SECTION, ELSET=CORE, MATERIAL=CORE" and d3 == []


def test_initial_temperature_and_steps(coil):
    model, deck = coil
    assert deck.one("*INITIAL CONDITIONS, TYPE=TEMPERATURE") == [f"NALL, {T0:g}", f"NREF, {T0:g}",
                                                                 f"NROT, {T0:g}"]
    text = deck.text
    steps = re.findall(r"^\*STEP.*?^\*END STEP$", text, flags=re.S | re.M)
    assert len(steps) == 2
    s1, s2 = (Deck(s) for s in steps)
    for s in (s1, s2):
        assert s.cards[0][0] == "*STEP, NLGEOM, INC=10000"
        assert s.find("*NODE PRINT") and s.one("*NODE PRINT, NSET=NREF") == ["U"]
        assert s.one("*NODE PRINT, NSET=NROT") == ["U"]
    nn = len(model.mesh.nodes)
    # step 1: the load P at T0 on the reference node, along -z for the coil (pulls the bottom down)
    assert s1.one("*CLOAD") == [f"{nn + 1}, 3, {-LOAD:g}"]
    assert not s1.find("*TEMPERATURE")
    inc = 1.0 / model.config.loading.load_increments
    assert _numbers(s1.one("*STATIC")[0]) == pytest.approx([inc, 1.0, inc / 256, inc])
    # step 2: heated to T_end, the load kept (not restated, not changed)
    assert s2.one("*TEMPERATURE") == [f"NALL, {T_END:g}", f"NREF, {T_END:g}", f"NROT, {T_END:g}"]
    assert not s2.find("*CLOAD") and not s2.find("*BOUNDARY")
    dt = model.config.loading.temperature_step / (T_END - T0)
    assert _numbers(s2.one("*STATIC")[0]) == pytest.approx([dt, 1.0, dt / 256, dt])


def test_heating_step_increment_is_capped_at_one(tmp_path):
    doc = _merge(COIL, loading={"temperature_step": 50.0})
    deck = Deck(write_inp(build_model(config_from_dict(doc)), tmp_path / "a.inp").read_text())
    statics = [d for h, d in deck.cards if h == "*STATIC"]
    assert _numbers(statics[1][0]) == pytest.approx([1.0, 1.0, 1.0 / 256, 1.0])


def test_cooling_deck_runs_table_over_both_ends(tmp_path):
    doc = _merge(COIL, loading={"T0": 40.0, "T_end": 35.0})
    deck = Deck(write_inp(build_model(config_from_dict(doc)), tmp_path / "c.inp").read_text())
    temps = [_numbers(line)[3] for line in deck.one("*EXPANSION, TYPE=ORTHO, ZERO=40")]
    assert temps == pytest.approx([35.0, 37.0, 39.0, 40.0])
    assert deck.one("*TEMPERATURE")[0] == "NALL, 35"


def test_straight_fiber_deck(fiber):
    model, deck = fiber
    nn = len(model.mesh.nodes)
    assert deck.one("*HEADING")[0].startswith("tcpa fiber:")
    # reduced integration: C3D20R hexahedra; wedges stay C3D15
    assert [h for h, _ in deck.find("*ELEMENT")] == ["*ELEMENT, TYPE=C3D15, ELSET=EWEDGE15",
                                                    "*ELEMENT, TYPE=C3D20R, ELSET=EHEXAHEDRON20"]
    # clamped bottom, rigid top, reference point on the axis at the top (0, 0, L)
    np.testing.assert_array_equal(np.array(_ints(deck.one("*NSET, NSET=CLAMPED"))) - 1,
                                  model.mesh.node_groups["bottom"])
    np.testing.assert_array_equal(np.array(_ints(deck.one("*NSET, NSET=RIGID"))) - 1,
                                  model.mesh.node_groups["top"])
    np.testing.assert_allclose(_numbers(deck.one("*NODE, NSET=NREF")[0])[1:], [0.0, 0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(model.mesh.nodes[model.mesh.node_groups["bottom"], 2], 0.0, atol=1e-12)
    # by symmetry u_x, u_y, ω_x, ω_y held; end_rotation = 'fixed' holds ω_z
    ref, rot = nn + 1, nn + 2
    assert deck.one("*BOUNDARY") == ["CLAMPED, 1, 3", f"{ref}, 1, 1", f"{ref}, 2, 2",
                                     f"{rot}, 1, 1", f"{rot}, 2, 2", f"{rot}, 3, 3"]
    # the fiber is pulled along +z; one load increment
    assert deck.one("*CLOAD") == [f"{ref}, 3, {LOAD:g}"]
    assert _numbers([d for h, d in deck.cards if h == "*STATIC"][0][0]) == pytest.approx([1.0, 1.0, 1 / 256, 1.0])


def test_check_exportable_refuses_hex27(tmp_path):
    cfg = config_from_dict(_merge(COIL, mesh={"element": "hex27", "integration": "full"}))
    with pytest.raises(ConfigError) as err:
        check_exportable(cfg)
    assert err.value.key == "mesh.element" and err.value.value == "hex27"
    assert "mesh.element" in str(err.value) and "hex20" in str(err.value)
    # write_inp checks too, before writing anything
    model = build_model(cfg)
    target = tmp_path / "no.inp"
    with pytest.raises(ConfigError, match=r"mesh\.element"):
        write_inp(model, target)
    assert not target.exists()


@pytest.mark.parametrize("over", [{}, {"mesh": {"integration": "reduced"}},
                                  {"mesh": {"orientation": "point"}}, {"model": {"kind": "fiber"}}])
def test_check_exportable_accepts_hex20(over):
    assert check_exportable(config_from_dict(_merge(COIL, **over))) is None


@pytest.mark.parametrize("changes,key", [({"model": {"kind": "periodic"}, "contact": {"enabled": False}}, "model.kind"),
                                         ({"loading": {"mode": "isometric", "load": 0.0}}, "loading.mode"),
                                         ({"loading": {"cycle": True}}, "loading.cycle")])
def test_what_the_deck_cannot_hold_is_refused(changes, key):
    with pytest.raises(ConfigError) as exc:
        check_exportable(config_from_dict(changes))
    assert exc.value.key == key
