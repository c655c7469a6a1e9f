"""Communication graphs (analytic Laplacian spectra, connectivity, edge checks) and leader trees."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shoal.errors import ParameterError, ScenarioError
from shoal.formation import graphs as gr


def test_named_topologies():
    assert gr.line(4) == [(0, 1), (1, 2), (2, 3)]
    assert gr.ring(4) == [(0, 1), (0, 3), (1, 2), (2, 3)]
    assert gr.ring(2) == [(0, 1)]
    assert gr.star(4) == [(0, 1), (0, 2), (0, 3)]
    assert gr.complete(4) == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    for name in gr.TOPOLOGIES:
        assert gr.edges_from(name, 1) == []
        edges = gr.edges_from(name, 6)
        assert edges == sorted(edges) and all(i < j for i, j in edges)


@pytest.mark.parametrize("name", ["line", "ring", "star", "complete"])
@pytest.mark.parametrize("n", [2, 3, 6])
def test_laplacian_is_symmetric_psd_with_zero_row_sums(name, n):
    lap = gr.laplacian(name, n)
    a = gr.adjacency(name, n)
    np.testing.assert_array_equal(a, a.T)
    assert set(np.unique(a)) <= {0.0, 1.0} and np.all(np.diag(a) == 0)
    np.testing.assert_array_equal(lap, lap.T)
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=0)
    assert np.linalg.eigvalsh(lap).min() > -1e-12


@pytest.mark.parametrize("n", [2, 3, 4, 5, 8, 13])
def test_algebraic_connectivity_matches_analytic_values(n):
    assert gr.algebraic_connectivity("line", n) == pytest.approx(2 * (1 - math.cos(math.pi / n)), rel=1e-10)
    if n >= 3:
        assert gr.algebraic_connectivity("ring", n) == pytest.approx(2 * (1 - math.cos(2 * math.pi / n)), rel=1e-10)
    assert gr.algebraic_connectivity("complete", n) == pytest.approx(n, rel=1e-10)
    # Star S_n: lambda_2 = 1 for n >= 3 (S_2 is K_2, lambda_2 = 2).
    assert gr.algebraic_connectivity("star", n) == pytest.approx(1.0 if n >= 3 else 2.0, rel=1e-10)


def test_connectivity():
    two_components = [(0, 1), (1, 2), (3, 4)]
    assert not gr.is_connected(two_components, 5)
    assert gr.algebraic_connectivity(two_components, 5) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(
        ParameterError,
        match=r"^communication graph is disconnected: vehicles \{3, 4\} cannot reach vehicle 0; "
        r"add an edge such as \[2, 3\]$",
    ):
        gr.require_connected(two_components, 5)
    with pytest.raises(ParameterError, match=r"vehicles \{2\} cannot reach vehicle 0; add an edge such as \[1, 2\]"):
        gr.require_connected([(0, 1)], 3)
    assert gr.is_connected("line", 5) and gr.is_connected([], 1)
    assert gr.require_connected([[2, 1], [0, 2]], 3) == [(0, 2), (1, 2)]
    assert gr.algebraic_connectivity([], 1) == 0.0


def test_edge_validation_errors():
    assert gr.edges_from([[2, 0], [1, 2]], 3) == [(0, 2), (1, 2)]
    with pytest.raises(ScenarioError, match=r"unknown communication graph 'rign' \(did you mean 'ring'\?\)"):
        gr.edges_from("rign", 3)
    with pytest.raises(ParameterError, match=r"graph\.edges\[1\]: vehicle 3 is out of range 0\.\.2 .*got \[0, 3\]"):
        gr.edges_from([[0, 1], [0, 3]], 3)
    with pytest.raises(ParameterError, match=r"graph\.edges\[0\]: vehicle -1 is out of range"):
        gr.edges_from([[-1, 1]], 3)
    with pytest.raises(ParameterError, match=r"graph\.edges\[0\]: .*self loop.*got \[1, 1\]"):
        gr.edges_from([[1, 1]], 3)
    with pytest.raises(
        ParameterError, match=r"graph\.edges\[2\]: edge \[1, 0\] duplicates graph\.edges\[0\] = \[0, 1\]"
    ):
        gr.edges_from([[0, 1], [1, 2], [1, 0]], 3)
    with pytest.raises(ParameterError, match=r"graph\.edges\[0\]: expected a pair \[i, j\]"):
        gr.edges_from([[0, 1, 2]], 3)
    with pytest.raises(ParameterError, match=r"graph\.edges\[0\]: expected a pair \[i, j\]"):
        gr.edges_from([[0.0, 1.0]], 3)
    with pytest.raises(ParameterError, match=r"graph\.n: expected an integer number of vehicles >= 1, got 0"):
        gr.edges_from([], 0)


def test_leader_chain_and_tree_depths():
    chain = gr.validate_leaders([None, 0, 1, 2])
    assert chain.depth == [0, 1, 2, 3] and chain.order == [0, 1, 2, 3]
    # Listed out of order: 3 follows 1 which follows 4, a root; 0 and 2 follow 4 too.
    depth, order = gr.validate_leaders([4, 4, 0, 1, -1])
    assert depth == [1, 1, 2, 2, 0]
    assert order == [4, 0, 1, 2, 3]
    lead = [4, 4, 0, 1, None]
    assert all(order.index(i) > order.index(lead[i]) for i in range(5) if lead[i] is not None)
    assert gr.validate_leaders([None]).depth == [0]
    assert gr.validate_leaders([None, -1, 0]).depth == [0, 0, 1]


def test_leader_errors():
    with pytest.raises(ParameterError, match=r"^leaders: vehicles follow each other in a cycle 1 -> 3 -> 2 -> 1;"):
        gr.validate_leaders([None, 3, 1, 2])
    with pytest.raises(ParameterError, match=r"cycle 0 -> 1 -> 0"):
        gr.validate_leaders([1, 0])
    with pytest.raises(ParameterError, match=r"leaders\[2\]: vehicle 2 cannot lead itself, got 2"):
        gr.validate_leaders([None, 0, 2])
    with pytest.raises(ParameterError, match=r"leaders\[1\]: expected a vehicle index 0\.\.2, or None / -1 .*got 5"):
        gr.validate_leaders([None, 5, 0])
    with pytest.raises(ParameterError, match=r"leaders\[1\]: .*got -2"):
        gr.validate_leaders([None, -2])
    with pytest.raises(ParameterError, match=r"leaders: .*empty"):
        gr.validate_leaders([])
