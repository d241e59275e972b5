"""The compiled grid searches (``_gridsearch.c``, built by ``pip install`` when a C compiler is present), or None."""

try:
    from mobika_server.planning import _gridsearch as gridsearch
except ImportError:  # no compiler at install: the planners use their numpy/scipy searches
    gridsearch = None
