import math

from contact_state_estimator import BasicContact
from contact_state_estimator.geometry.domains import build_domains, children_of


def test_children_are_subsets_of_size_min_n_minus_1_and_3():
    assert children_of(frozenset()) == ()
    assert children_of(frozenset({4})) == (frozenset(),)
    assert len(children_of(frozenset({0, 1, 2}))) == 3
    assert all(len(c) == 3 for c in children_of(frozenset(range(5))))
    assert len(children_of(frozenset(range(5)))) == 10


def test_closure_and_proposition_5():
    contacts = [BasicContact(f'c{i}', [[i, 0.0]], math.pi / 2, 0.1) for i in range(5)]
    domains = build_domains(contacts, [frozenset(range(5))])
    assert frozenset() in domains
    assert all(len(k) != 4 for k in domains)          # size 5 goes straight to size 3
    assert domains[frozenset(range(5))].pieces == ()  # E' is empty for n > 3
    assert len(domains[frozenset({0, 1})].pieces) == 1
    assert len(domains[frozenset({0, 1, 2})].pieces) == 1
