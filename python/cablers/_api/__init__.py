"""The implementation of :mod:`cablers.api` beyond the modal functions (internal).

The public names are those of :mod:`cablers.api` and :mod:`cablers`; the modules here:

- ``common``: the default tolerances, the checks of the solver arguments (tolerances, step
  limits, threads), the message tidying of every public function, the fields every solution
  takes from the core's result and the raising of a failed solve;
- ``solvers``: :func:`~cablers.solve_deterministic`, :func:`~cablers.solve_moments` and their
  batches;
- ``rhs``: the right-hand sides, the linearization and the sway filter (the building blocks);
- ``montecarlo``: :func:`~cablers.monte_carlo`.
"""
