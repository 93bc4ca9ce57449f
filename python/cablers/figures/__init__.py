"""Every figure of cablers, as matplotlib ``Figure`` objects built directly (no ``pyplot``, no
global state). The public namespace is :mod:`cablers.plot`; the modules here:

- ``paper``: the paper's Fig. 2–4, the modal figure and the Monte Carlo comparison;
- ``design``: the sweep heat map and the TMD optimisation's convergence;
- ``modes``: the convergence in the number of modes;
- ``sway``: the spectra of the stochastic sway models;
- ``travel``: a travel profile; ``parking``: a parking map;
- ``exceedance``: the first-passage probabilities of a result and of a run file's
  ``[exceedance]`` table.

The submodules import matplotlib only when a figure is drawn.
"""
