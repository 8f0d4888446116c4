"""The sparse direct solvers agree on tcpa's own tangent (a heated coil's, indefinite-capable
symmetric), reuse their analysis across factorisations, and report a singular matrix."""

import numpy as np
import pytest
import scipy.sparse as sp

from tcpa.config import config_from_dict
from tcpa.fem.assembly import State
from tcpa.fem.model import build_model
from tcpa.solve.linear import LinearSolveError, LinearSolver, matvec


@pytest.fixture(scope="module")
def tangent():
    cfg = config_from_dict({"geometry": {"turns": 1.0}, "contact": {"enabled": False}})
    model = build_model(cfg)
    st = model.structure
    C, E = model.material_arrays(80.0)
    a = st.assemble(State(np.zeros_like(model.mesh.nodes)), C, E, model.load_vector(0.1))
    r, data = a.residual, a.tangent
    return st.upper_matrix(data), st.matrix(data), -r


@pytest.mark.parametrize("kind", ["pardiso", "mumps", "superlu"])
def test_solvers_agree_and_reuse_their_analysis(tangent, kind):
    if kind == "mumps":
        pytest.importorskip("mumps")
    upper, full, b = tangent
    ls = LinearSolver(kind)
    assert ls.kind == kind
    ref = LinearSolver("superlu")
    ref.factorize(upper, full)
    x_ref = ref.solve(b)
    for scale in (1.0, 2.0):  # the second factorisation reuses the first one's analysis
        up, fu = upper.copy(), full.copy()
        up.data *= scale
        fu.data *= scale
        ls.factorize(up, fu)
        x = ls.solve(b)
        assert np.linalg.norm(fu @ x - b) <= 1e-9 * np.linalg.norm(b)
        assert np.abs(x - x_ref / scale).max() <= 1e-7 * np.abs(x_ref / scale).max()


@pytest.mark.parametrize("kind", ["pardiso", "mumps", "superlu"])
def test_unsymmetric_matrix_is_solved_when_no_upper_triangle_is_given(kind):
    if kind == "mumps":
        pytest.importorskip("mumps")
    rng = np.random.default_rng(3)
    n = 200
    A = sp.random(n, n, density=0.03, random_state=rng) + sp.diags(rng.uniform(1, 2, n))
    A = (A + sp.random(n, n, density=0.0, random_state=rng)).tocsr()
    A.sort_indices()
    assert abs(A - A.T).max() > 0.1  # clearly unsymmetric
    b = rng.normal(size=n)
    ls = LinearSolver(kind)
    ls.factorize(None, A)
    x = ls.solve(b)
    assert np.linalg.norm(A @ x - b) <= 1e-9 * np.linalg.norm(b)
    ls.factorize(None, A)  # the analysis reused
    assert np.allclose(ls.solve(b), x, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("kind", ["mumps", "superlu"])
def test_singular_matrix_is_reported(kind):
    if kind == "mumps":
        pytest.importorskip("mumps")
    A = sp.csr_matrix(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 2.0]]))
    ls = LinearSolver(kind)
    with pytest.raises(LinearSolveError):
        ls.factorize(sp.triu(A).tocsr(), A)
        ls.solve(np.ones(3))


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096 / 1e6


def test_a_dropped_solver_frees_its_factors():
    """PARDISO's factors live in MKL's memory, outside Python's heap: a process that runs many
    models (a study's worker) must not keep each one's factors (it grew by one factorisation,
    ~130 MB at the default mesh, per run). MUMPS frees its own with its context."""
    cfg = config_from_dict({"contact": {"enabled": False}})  # the default coil
    model = build_model(cfg)
    st = model.structure
    C, E = model.material_arrays(80.0)
    a = st.assemble(State(np.zeros_like(model.mesh.nodes)), C, E, model.load_vector(0.1))
    r, data = a.residual, a.tangent
    upper, full = st.upper_matrix(data), st.matrix(data)

    def cycle():
        ls = LinearSolver("pardiso")
        ls.factorize(upper, full)
        ls.solve(-r)
        return (int(ls._pardiso.iparm[15]) + int(ls._pardiso.iparm[16])) / 1e3  # MB, MKL's count

    factors = cycle()  # also loads the library and its workspace
    assert factors > 20.0  # the test measures something
    before = _rss_mb()
    for _ in range(4):
        cycle()
    growth = _rss_mb() - before
    assert growth < factors, (factors, growth)  # four leaked factorisations would be 4 × factors


def _pardiso_or_skip() -> LinearSolver:
    ls = LinearSolver("pardiso")
    if ls.kind != "pardiso":
        pytest.skip("PARDISO not available")
    return ls


def test_pardisos_flop_count_follows_a_new_pattern(tangent):
    # the count that decides where GMRES may stand in for a factorisation (solver.krylov_min_gflop)
    # is the present pattern's: a denser pattern, analysed by the same solver, counts more
    upper, full, _ = tangent
    ls = _pardiso_or_skip()
    assert ls.factor_gflop is None
    ls.factorize(upper, full)
    first = ls.factor_gflop
    n = full.shape[0]
    coupling = sp.random(n, n, density=2e-3, random_state=np.random.default_rng(1))
    dense = (full + 1e-6 * (coupling + coupling.T) + sp.eye(n)).tocsr()
    dense.sort_indices()
    ls.factorize(sp.triu(dense).tocsr(), dense)
    fresh = LinearSolver("pardiso")
    fresh.factorize(sp.triu(dense).tocsr(), dense)
    assert first > 0 and ls.factor_gflop > 1.5 * first
    assert ls.factor_gflop == pytest.approx(fresh.factor_gflop)
    assert LinearSolver("superlu").factor_gflop is None


@pytest.fixture(scope="module")
def five_turn_system():
    """(upper, full, b): the default coil's tangent at 80 °C and its heated residual's -r."""
    cfg = config_from_dict({"contact": {"enabled": False}})  # the default coil
    model = build_model(cfg)
    st = model.structure
    C, E = model.material_arrays(80.0)
    a = st.assemble(State(np.zeros_like(model.mesh.nodes)), C, E, model.load_vector(0.1))
    return st.upper_matrix(a.tangent), st.matrix(a.tangent), -a.residual


@pytest.fixture(scope="module")
def five_turn_tangent(five_turn_system):
    return five_turn_system[:2]


def _ordering_choice(upper, full, symmetric: bool):
    """(the ordering a solver takes, its GFlop, {ordering: GFlop} of each analysed alone)."""
    ls = _pardiso_or_skip()
    ls.factorize(upper if symmetric else None, full)
    assert ls.analyses == 2  # each ordering once, the loser's handle released
    b = full @ np.linspace(1.0, 2.0, full.shape[0])  # the kept handle's factors are the matrix's
    assert np.linalg.norm(full @ ls.solve(b) - b) <= 1e-9 * np.linalg.norm(b)
    counts = {}
    given = upper if symmetric else full
    for order in (2, 0):  # METIS nested dissection, approximate minimum degree
        one = LinearSolver("pardiso")
        one._ia = (given.indptr + 1).astype(np.int32)
        one._ja = (given.indices + 1).astype(np.int32)
        one._analyse(-2 if symmetric else 11, given.data, order)
        counts[order] = one.factor_gflop
        one.release()
    return int(ls._pardiso.iparm[1]), ls.factor_gflop, counts


@pytest.mark.parametrize("symmetric", [True, False])
def test_pardiso_takes_the_ordering_with_fewer_flops(tangent, five_turn_tangent, symmetric):
    # one turn: nested dissection needs fewer flops; the slender five-turn coil: minimum degree
    # (analysed first, so that its handle is the one kept); each case takes its cheaper ordering
    chosen = []
    for upper, full in (tangent[:2], five_turn_tangent):
        order, gflop, counts = _ordering_choice(upper, full, symmetric)
        assert counts[2] != counts[0]
        assert gflop == pytest.approx(min(counts.values()))
        assert order == min(counts, key=counts.get)
        chosen.append(order)
    assert sorted(chosen) == [0, 2]  # both outcomes were exercised


def test_a_given_ordering_is_analysed_alone(tangent):
    upper, full, b = tangent
    ls = _pardiso_or_skip()
    ls.factorize(upper, full, ordering=0)  # minimum degree, which the one-turn coil would not take
    assert (ls.analyses, int(ls._pardiso.iparm[1])) == (1, 0)
    assert np.linalg.norm(full @ ls.solve(b) - b) <= 1e-9 * np.linalg.norm(b)


def test_single_precision_factors_precondition_to_double_accuracy(five_turn_system):
    # PARDISO in single precision (solver.factor_precision = "single"): the factors and their
    # solves are float32, so a solve alone meets the heated coil's residual only to ~1e-3 (its
    # error is in the soft coil's few compliant modes); GMRES against the double matrix,
    # preconditioned by them, reaches 1e-10 in some 25 iterations
    from tcpa.solve.newton import _gmres

    upper, full, b = five_turn_system
    _pardiso_or_skip()
    single, double = LinearSolver("pardiso", "single"), LinearSolver("pardiso")
    for ls in (single, double):
        ls.factorize(upper, full)
    assert single._data.dtype == np.float32 and double._data.dtype == np.float64
    rel = lambda x: np.linalg.norm(full @ x - b) / np.linalg.norm(b)  # noqa: E731
    r_single, r_double = rel(single.solve(b)), rel(double.solve(b))
    assert r_double < 1e-10
    assert 1e-8 < r_single < 2e-3  # single precision's rounding, about what Newton asks of GMRES
    x, k = _gmres(full, b, single.precondition, 1e-10, 40)
    assert x is not None and rel(x) <= 1e-10
    # and half the memory: MKL's count of the factors' size (kB)
    assert single._pardiso.iparm[16] < 0.7 * double._pardiso.iparm[16]
    single.release()  # frees the single-precision factors without error
    # an unsymmetric tangent is factorised in double whatever the setting (its analysis depends
    # on the values it is given; see LinearSolver._defaults)
    single.factorize(None, full)
    assert single._data.dtype == np.float64 and rel(single.solve(b)) < 1e-10


def test_auto_precision_factorises_each_pattern_as_it_is_told(five_turn_system):
    # solver.factor_precision = "auto": the precision is decided with each new pattern's
    # analysis (the model asks for single once contact couples the turns), and kept for it
    upper, full, b = five_turn_system
    _pardiso_or_skip()
    ls = LinearSolver("pardiso", "auto")
    rel = lambda x: np.linalg.norm(full @ x - b) / np.linalg.norm(b)  # noqa: E731
    ls.factorize(upper, full)  # told nothing: double
    assert ls._data.dtype == np.float64 and not ls.single and rel(ls.solve(b)) < 1e-10
    # the same pattern again: its analysis and precision are kept whatever it is told now
    ls.factorize(upper, full, precision="single")
    assert ls._data.dtype == np.float64 and ls.analyses == 2 and ls.single_factorizations == 0
    # a new pattern (the same matrix on new index arrays, as a grown pattern's would be)
    upper2 = sp.csr_matrix((upper.data, upper.indices.copy(), upper.indptr.copy()), shape=upper.shape)
    ls.factorize(upper2, full, precision="single")
    assert ls._data.dtype == np.float32 and ls.single and ls.analyses == 4
    assert 1e-8 < rel(ls.solve(b)) < 2e-3 and ls.single_factorizations == 1
    # an unsymmetric tangent is factorised in double whatever it is told
    ls.factorize(None, full, precision="single")
    assert ls._data.dtype == np.float64 and not ls.single and rel(ls.solve(b)) < 1e-10
    assert (ls.factorizations, ls.single_factorizations) == (4, 1)
    ls.release()
    # a solver set to double or single does not listen
    for setting, dtype in (("double", np.float64), ("single", np.float32)):
        fixed = LinearSolver("pardiso", setting)
        fixed.factorize(upper, full, precision="single" if setting == "double" else "double")
        assert fixed._data.dtype == dtype
        fixed.release()


def test_an_unknown_precision_is_refused():
    with pytest.raises(ValueError, match="precision = 'half': must be 'double', 'single' or 'auto'"):
        LinearSolver("pardiso", "half")


def test_the_compiled_product_gives_scipys_bits(tangent):
    # the tangent's full matrix times a vector: the same bits as SciPy's product, row by row
    _, full, b = tangent
    x = np.random.default_rng(3).normal(size=full.shape[0])
    assert np.array_equal(matvec(full, x), full @ x)
    # an unsymmetric CSR matrix with empty rows, and what is not a CSR matrix of doubles
    m = sp.random(50, 40, density=0.1, format="csr", random_state=4)
    m[7, :] = 0.0
    m.eliminate_zeros()
    v = np.random.default_rng(5).normal(size=40)
    assert np.array_equal(matvec(m, v), m @ v)
    assert np.array_equal(matvec(m.toarray(), v), m.toarray() @ v)
    assert np.array_equal(matvec(m.astype(np.float32), v), m.astype(np.float32) @ v)


def test_nested_dissection_repeats_itself_on_more_than_one_thread():
    # the classic parallel factorisation of a nested-dissection ordering summed in a varying
    # order (the default coil's solutions 5e-15 apart between fresh solvers), so a run at
    # two threads did not repeat itself; MKL's improved two-level factorisation does
    probe = LinearSolver("pardiso")
    if probe.kind != "pardiso" or probe._pardiso.libmkl.MKL_Get_Max_Threads() < 2:
        pytest.skip("needs PARDISO on at least two threads")
    model = build_model(config_from_dict({"contact": {"enabled": False}}))  # the default coil
    st = model.structure
    C, E = model.material_arrays(23.0)
    a = st.assemble(State(np.zeros_like(model.mesh.nodes)), C, E, model.load_vector(0.1), True)
    upper, full = st.upper_matrix(a.tangent), st.matrix(a.tangent)
    b = np.random.default_rng(7).normal(size=full.shape[0])
    solutions = []
    for _ in range(6):
        ls = LinearSolver("pardiso", "double")
        for _ in range(3):  # a Newton run factorises the same pattern again and again
            ls.factorize(upper, full, ordering=2)
        solutions.append(ls.precondition(b))
        ls.release()
    assert all(np.array_equal(x, solutions[0]) for x in solutions[1:])
    # and an unsymmetric one (PARDISO's real unsymmetric type: CalculiX's law here, friction)
    model = build_model(config_from_dict({"contact": {"enabled": False},
                                          "material": {"thermal_strain": "secant",
                                                       "thermal_measure": "gradient"}}))
    problem = model.problem(23.0, 0.1)
    full = model.structure.matrix(problem.evaluate(model.initial_state(), True).tangent)
    solutions = []
    for _ in range(5):
        ls = LinearSolver("pardiso", "double")
        for _ in range(3):
            ls.factorize(None, full, ordering=2)
        solutions.append(ls.precondition(b))
        ls.release()
    assert all(np.array_equal(x, solutions[0]) for x in solutions[1:])
