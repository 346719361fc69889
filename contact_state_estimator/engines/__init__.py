"""Per-sample tests of a wrench's box against the domains.

- :mod:`.separating_axis`: the separating-axis test per convex piece (the default);
- :mod:`.paper`: the paper's conditions (8)-(16), vectorised;
- :mod:`.lazy_paper`: the paper's lazy, memoised ``classify`` recursion (a cross-check).
"""
